//! What a newcomer reads: warnings that survive `--quiet`, suggestions for misspelt flags, the
//! environment and lights in `info`, stats that say what was run, and the small conveniences
//! (`--samples 0..N` of a stratified render, `--uniform-env --env-scale`).

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn run(args: &[&str], cwd: &Path) -> Output {
    Command::new(common::bin()).args(args).current_dir(cwd).output().expect("run embrace")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn bundled(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes").join(name).to_string_lossy().into_owned()
}

/// A 64×32 lat-long EXR of radiance 1 whose first `n` texels are `value`.
fn map_with(dir: &Path, name: &str, n: usize, value: f32) -> PathBuf {
    let mut texels = vec![glam::Vec3::ONE; 64 * 32];
    for t in texels.iter_mut().take(n) {
        *t = glam::Vec3::splat(value);
    }
    let path = dir.join(name);
    embrace::film::write_exr(&path, 64, 32, &texels).expect("write map");
    path
}

#[test]
fn quiet_hides_progress_and_summary_but_not_warnings() {
    let dir = tempfile::tempdir().expect("tempdir");
    // The furnace names no map: the default-sky warning must print under --quiet too.
    let furnace = bundled("furnace.glb");
    let args = ["render", &furnace, "--width", "8", "--height", "8", "--spp", "1", "-o", "f.exr"];
    let loud = stderr(&run(&args, dir.path()));
    let quiet = stderr(&run(&[&args[..], &["--quiet"]].concat(), dir.path()));
    assert!(loud.contains("warning") && loud.contains("default uniform sky"), "{loud}");
    assert!(loud.contains(" spp "), "the summary line: {loud}");
    assert!(quiet.contains("default uniform sky"), "warnings survive --quiet: {quiet}");
    assert!(!quiet.contains(" spp "), "no summary under --quiet: {quiet}");
    // --uniform-env asks for the sky: no warning then.
    let asked = stderr(&run(&[&args[..], &["--quiet", "--uniform-env"]].concat(), dir.path()));
    assert!(asked.is_empty(), "{asked}");
}

#[test]
fn a_misspelt_flag_suggests_the_nearest() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = run(&["render", &bundled("furnace.glb"), "--sp", "4"], dir.path());
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("'--spp'"), "suggests --spp: {err}");
    let out = run(&["render", &bundled("furnace.glb"), "--tonemapp", "agx"], dir.path());
    assert!(stderr(&out).contains("tip:"), "{}", stderr(&out));
}

#[test]
fn info_names_the_environment_and_the_lights() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = run(&["info", &bundled("furnace.glb")], dir.path());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("environment none: the default uniform sky"), "{text}");
    assert!(text.contains("lights      the environment"), "{text}");
    let out = run(&["info", &bundled("studio.glb")], dir.path());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.lines().any(|l| l.starts_with("environment ") && l.contains("latlong")), "{text}");
    let json = run(&["info", &bundled("studio.glb"), "--json"], dir.path());
    let v: serde_json::Value = serde_json::from_slice(&json.stdout).expect("json");
    assert_eq!(v["lights"]["punctual"], 0);
    assert_eq!(v["environment_mapping"], "latlong");
    if let Some(cornell) = common::asset("models/cornell_box.glb") {
        let out = run(&["info", cornell.to_str().expect("utf-8")], dir.path());
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.contains("emissive triangle(s) in 1 material(s)"), "{text}");
    }
}

#[test]
fn stats_say_what_was_run() {
    let dir = tempfile::tempdir().expect("tempdir");
    let furnace = bundled("furnace.glb");
    let args = ["render", &furnace, "--width", "8", "--height", "8", "--spp", "2", "--stats", "s.json", "--quiet"];
    let out = run(&args, dir.path());
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("s.json")).expect("stats")).expect("json");
    assert_eq!(v["scene"], furnace.as_str());
    assert_eq!(v["version"], env!("CARGO_PKG_VERSION"));
    let command = v["command"].as_str().expect("command");
    assert!(
        command.ends_with(&format!("render {furnace} --width 8 --height 8 --spp 2 --stats s.json --quiet")),
        "{command}"
    );
}

#[test]
fn samples_from_zero_of_a_stratified_render_are_the_whole_render() {
    let dir = tempfile::tempdir().expect("tempdir");
    let furnace = bundled("studio.glb");
    let base = ["render", &furnace, "--width", "8", "--height", "8", "--sampler", "stratified", "--quiet"];
    let a = run(&[&base[..], &["--samples", "0..16", "-o", "a.exr"]].concat(), dir.path());
    assert!(a.status.success(), "{}", stderr(&a));
    let b = run(&[&base[..], &["--spp", "16", "-o", "b.exr"]].concat(), dir.path());
    assert!(b.status.success(), "{}", stderr(&b));
    common::assert_same_image(&dir.path().join("a.exr"), &dir.path().join("b.exr"), "--samples 0..16 and --spp 16");
    // Any other range still needs the total.
    let c = run(&[&base[..], &["--samples", "4..16", "-o", "c.exr"]].concat(), dir.path());
    assert_eq!(c.status.code(), Some(2), "{}", stderr(&c));
    assert!(stderr(&c).contains("--spp"), "{}", stderr(&c));
}

#[test]
fn uniform_env_with_a_scale_lights_by_that_radiance() {
    let dir = tempfile::tempdir().expect("tempdir");
    let furnace = bundled("furnace.glb");
    // Camera rays that miss see the sky itself: every pixel of a sky-only view reads S.
    let args = ["render", &furnace, "--width", "4", "--height", "4", "--spp", "1", "--quiet", "--uniform-env"];
    for (scale, name) in [("1", "one.exr"), ("2.5", "s.exr")] {
        let out = run(
            &[&args[..], &["--env-scale", scale, "--eye", "0,0,50", "--target", "0,0,100", "-o", name]].concat(),
            dir.path(),
        );
        assert!(out.status.success(), "{}", stderr(&out));
    }
    assert_eq!(image_mean(&dir.path().join("one.exr")), 1.0);
    assert_eq!(image_mean(&dir.path().join("s.exr")), 2.5);
}

/// The mean of an RGB EXR's red channel.
fn image_mean(path: &Path) -> f32 {
    let img = exr::prelude::read_first_rgba_layer_from_file(
        path,
        |res, _| vec![0f32; res.width() * res.height()],
        |px: &mut Vec<f32>, pos, (r, _g, _b, _a): (f32, f32, f32, f32)| px[pos.y() * 4 + pos.x()] = r,
    )
    .expect("read exr");
    let px = img.layer_data.channel_data.pixels;
    px.iter().sum::<f32>() / px.len() as f32
}

#[test]
fn slightly_negative_map_texels_are_zeroed_with_one_warning() {
    let dir = tempfile::tempdir().expect("tempdir");
    let furnace = bundled("furnace.glb");
    let slight = map_with(dir.path(), "slight.exr", 3, -1e-3);
    let out = run(
        &[
            "render",
            &furnace,
            "--env",
            slight.to_str().expect("utf-8"),
            "--width",
            "4",
            "--height",
            "4",
            "--spp",
            "1",
            "-o",
            "a.exr",
            "--quiet",
        ],
        dir.path(),
    );
    let err = stderr(&out);
    assert!(out.status.success(), "{err}");
    assert_eq!(err.matches("warning").count(), 1, "{err}");
    assert!(err.contains("3 texel(s) slightly negative"), "{err}");
    // Negative texels that carry real power are still refused without --env-sanitize.
    let heavy = map_with(dir.path(), "heavy.exr", 200, -0.5);
    let out = run(
        &[
            "render",
            &furnace,
            "--env",
            heavy.to_str().expect("utf-8"),
            "--width",
            "4",
            "--height",
            "4",
            "--spp",
            "1",
            "-o",
            "b.exr",
            "--quiet",
        ],
        dir.path(),
    );
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("--env-sanitize"), "{}", stderr(&out));
    // Blender's own interior map (5,053 texels near −1.6e−4) renders by default.
    if let Some(interior) = common::asset("hdri/blender_interior_1k.exr") {
        let out = run(
            &[
                "render",
                &furnace,
                "--env",
                interior.to_str().expect("utf-8"),
                "--width",
                "4",
                "--height",
                "4",
                "--spp",
                "1",
                "-o",
                "c.exr",
                "--quiet",
            ],
            dir.path(),
        );
        assert!(out.status.success(), "{}", stderr(&out));
        assert!(stderr(&out).contains("texel(s) slightly negative"), "{}", stderr(&out));
    }
}

#[test]
fn stock_metallic_roughness_assets_do_not_warn_about_energy() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut seen = 0;
    for asset in ["models/DamagedHelmet.glb", "models/Suzanne/Suzanne.gltf", "models/Duck.glb"] {
        let Some(path) = common::asset(asset) else { continue };
        seen += 1;
        let out = run(&["info", path.to_str().expect("utf-8")], dir.path());
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "{asset}: {}", stderr(&out));
        assert!(!text.contains("energy conservation"), "{asset}: {text}");
    }
    if seen == 0 {
        eprintln!("skipped: the shared assets (DamagedHelmet, Suzanne, Duck) are absent");
    }
}
