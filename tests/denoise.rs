//! `--denoise` (SPEC section 8): without the cargo feature it is exit 2 naming it; with it, the
//! denoised image is much closer to a converged render than the noisy one, the EXR keeps the
//! noisy image bit for bit, and merging denoised partials gives what one render gives.

mod common;

use std::path::Path;
use std::process::{Command, Output};

fn run(args: &[&str], cwd: &Path) -> Output {
    Command::new(common::bin()).args(args).arg("--quiet").current_dir(cwd).output().expect("run embrace")
}

fn studio() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/studio.glb").to_string_lossy().into_owned()
}

/// The exit code, and stderr's lines.
fn failure(o: &Output) -> (Option<i32>, Vec<String>) {
    (o.status.code(), String::from_utf8_lossy(&o.stderr).lines().map(str::to_owned).collect())
}

#[cfg(not(feature = "denoise"))]
#[test]
fn without_the_feature_denoise_is_exit_2_naming_it_before_anything_loads() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let s = studio();
    // A part that does not exist: the feature is refused before any file is read.
    for args in [
        vec!["render", &s, "--width", "8", "--height", "8", "--spp", "1", "--denoise", "-o", "x.exr"],
        vec!["merge", "missing.part", "--denoise", "-o", "x.exr"],
    ] {
        let (code, lines) = failure(&run(&args, d));
        assert_eq!(code, Some(2), "{args:?}: {lines:?}");
        assert_eq!(lines.len(), 1, "{args:?}: {lines:?}");
        assert!(lines[0].contains("--features denoise"), "{args:?}: {lines:?}");
        assert!(!d.join("x.exr").exists(), "{args:?} wrote an image");
    }
}

#[cfg(feature = "denoise")]
mod with_oidn {
    use super::*;
    use std::collections::BTreeMap;

    fn ok(o: &Output, what: &str) {
        assert!(o.status.success(), "{what}: exit {:?}: {}", o.status.code(), String::from_utf8_lossy(&o.stderr));
    }

    /// Every channel of an EXR by name.
    fn channels(path: &Path) -> BTreeMap<String, Vec<f32>> {
        use exr::prelude::*;
        let image = read()
            .no_deep_data()
            .largest_resolution_level()
            .all_channels()
            .first_valid_layer()
            .all_attributes()
            .from_file(path)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let list = image.layer_data.channel_data.list;
        list.iter().map(|c| (c.name.to_string(), c.sample_data.values_as_f32().collect())).collect()
    }

    fn rgb(c: &BTreeMap<String, Vec<f32>>, prefix: &str) -> Vec<[f32; 3]> {
        let ch = |n: &str| &c[&format!("{prefix}{n}")];
        let (r, g, b) = (ch("R"), ch("G"), ch("B"));
        (0..r.len()).map(|i| [r[i], g[i], b[i]]).collect()
    }

    /// Mean over pixels and channels of (x − r)² / (r² + 0.01): the error relative to the
    /// reference's brightness (0.01 keeps the dark pixels from dominating).
    fn rel_mse(x: &[[f32; 3]], r: &[[f32; 3]]) -> f64 {
        let e: f64 = x
            .iter()
            .zip(r)
            .flat_map(|(p, q)| (0..3).map(move |c| (p[c] as f64, q[c] as f64)))
            .map(|(p, q)| (p - q).powi(2) / (q * q + 0.01))
            .sum();
        e / (3 * x.len()) as f64
    }

    const SIZE: [&str; 4] = ["--width", "96", "--height", "64"];

    fn render(extra: &[&str], d: &Path, what: &str) {
        let s = studio();
        let mut a = vec!["render", &s];
        a.extend(SIZE);
        a.extend(extra);
        ok(&run(&a, d), what);
    }

    #[test]
    fn the_denoised_image_is_5x_closer_to_the_reference_and_the_noisy_one_is_kept_bit_for_bit() {
        let dir = tempfile::tempdir().expect("tempdir");
        let d = dir.path();
        render(&["--spp", "4", "--denoise", "-o", "dn.exr", "--stats", "dn.json"], d, "denoised");
        render(&["--spp", "4", "-o", "plain.exr"], d, "plain");
        // The reference's own noise adds about 4/1024 of the noisy image's error to both figures.
        render(&["--spp", "1024", "-o", "ref.exr"], d, "reference");
        let (dn, plain, reference) =
            (channels(&d.join("dn.exr")), channels(&d.join("plain.exr")), channels(&d.join("ref.exr")));
        let names: Vec<&str> = dn.keys().map(String::as_str).collect();
        assert_eq!(names, ["A", "B", "G", "R", "noisy.B", "noisy.G", "noisy.R"], "no AOV layer unless --aov asks");
        for c in ["R", "G", "B"] {
            let (a, b) = (&dn[&format!("noisy.{c}")], &plain[c]);
            assert!(
                a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits()),
                "noisy.{c} is not the plain render's {c}"
            );
        }
        assert_eq!(dn["A"], plain["A"]);
        let r = rgb(&reference, "");
        let (noisy, denoised) = (rel_mse(&rgb(&plain, ""), &r), rel_mse(&rgb(&dn, ""), &r));
        eprintln!("relative MSE against 1024 spp: {noisy:.5} noisy, {denoised:.5} denoised at 4 spp");
        assert!(denoised * 5.0 < noisy, "relative MSE {noisy} noisy, {denoised} denoised");
        let stats: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("dn.json")).expect("stats")).expect("json");
        assert_eq!(stats["denoised"], true);
        assert!(stats["oidn_version"].as_str().is_some_and(|v| v.starts_with("2.")), "{}", stats["oidn_version"]);
        assert!(stats["seconds_denoise"].as_f64().is_some_and(|s| s > 0.0), "{}", stats["seconds_denoise"]);
    }

    #[test]
    fn merging_denoised_partials_gives_the_bits_of_one_denoised_render() {
        let dir = tempfile::tempdir().expect("tempdir");
        let d = dir.path();
        let method = ["--strategy", "mis", "--sampler", "sobol", "--spp", "8"];
        for (range, part) in [("0..3", "a.part"), ("3..8", "b.part")] {
            let mut a = method.to_vec();
            a.extend(["--samples", range, "--denoise", "--partial", part]);
            render(&a, d, range);
        }
        let mut whole = method.to_vec();
        whole.extend(["--denoise", "--aov", "albedo", "-o", "whole.exr", "--png", "whole.png"]);
        render(&whole, d, "whole");
        let o = run(&["merge", "a.part", "b.part", "--denoise", "-o", "merged.exr", "--png", "merged.png"], d);
        ok(&o, "merge");
        let (m, w) = (channels(&d.join("merged.exr")), channels(&d.join("whole.exr")));
        // The parts were rendered without --aov albedo: the merge has no albedo layer.
        let names: Vec<&String> = w.keys().filter(|k| !k.starts_with("albedo.")).collect();
        assert_eq!(m.keys().collect::<Vec<_>>(), names);
        for (name, values) in &m {
            let same = values.iter().zip(&w[name]).all(|(a, b)| a.to_bits() == b.to_bits());
            assert!(same, "channel {name} differs between the merge and the render");
        }
        assert_ne!(m["R"], m["noisy.R"], "the image was not denoised");
        let png = |n: &str| std::fs::read(d.join(n)).expect("png");
        assert!(png("merged.png") == png("whole.png"), "the PNGs differ");
    }

    #[test]
    fn compare_measures_a_denoised_method_on_the_same_samples() {
        let dir = tempfile::tempdir().expect("tempdir");
        let d = dir.path();
        let s = studio();
        let mut a = vec!["compare", &s, "--methods", "mis/sobol,mis/sobol+denoise", "--spp", "4", "--seeds", "1"];
        a.extend(SIZE);
        a.extend(["--reference-spp", "1024", "--out", "out"]);
        ok(&run(&a, d), "compare");
        let text = std::fs::read_to_string(d.join("out/results.csv")).expect("csv");
        let mut lines = text.lines().map(|l| l.split(',').collect::<Vec<_>>());
        let header = lines.next().expect("header");
        let col = |name: &str| header.iter().position(|h| *h == name).expect(name);
        let rel_mse = |method: &str| -> f64 {
            let rows: Vec<Vec<&str>> = text.lines().skip(1).map(|l| l.split(',').collect()).collect();
            let row = rows.iter().find(|r| r[col("method")] == method).unwrap_or_else(|| panic!("{method}: no row"));
            row[col("rel_mse")].parse().expect("f64")
        };
        let (noisy, denoised) = (rel_mse("mis/sobol"), rel_mse("mis/sobol+denoise"));
        assert!(denoised * 5.0 < noisy, "compare's relative MSE: {noisy} noisy, {denoised} denoised");
    }

    #[test]
    fn merge_denoise_of_parts_without_guides_is_exit_2_naming_the_part() {
        let dir = tempfile::tempdir().expect("tempdir");
        let d = dir.path();
        render(&["--strategy", "mis", "--sampler", "sobol", "--spp", "2", "--partial", "plain.part"], d, "part");
        let (code, lines) = failure(&run(&["merge", "plain.part", "--denoise", "-o", "m.exr"], d));
        assert_eq!(code, Some(2), "{lines:?}");
        assert_eq!(lines.len(), 1, "{lines:?}");
        assert!(lines[0].contains("plain.part") && lines[0].contains("albedo and normal"), "{lines:?}");
        assert!(!d.join("m.exr").exists());
        // Without --denoise the same parts merge.
        ok(&run(&["merge", "plain.part", "-o", "m.exr"], d), "plain merge");
    }
}
