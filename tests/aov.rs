//! The alpha channel, `--transparent` and the `--aov` layers (SPEC section 8): exact values on
//! scenes with known answers, and merged partials with AOVs the same bits as one render.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use embrace::scene::procedural::{uv_sphere, write_glb, MaterialData, MeshData, SceneSpec};
use glam::Vec3;

/// A camera at the origin looking down −Z, 40° vertical field of view.
const VIEW: [&str; 6] = ["--eye", "0,0,0", "--target", "0,0,-1", "--fov", "40"];

fn run(args: &[&str], cwd: &Path) -> Output {
    Command::new(common::bin()).args(args).arg("--quiet").current_dir(cwd).output().expect("run embrace")
}

fn ok(o: &Output) {
    assert!(o.status.success(), "exit {:?}: {}", o.status.code(), String::from_utf8_lossy(&o.stderr));
}

/// A triangle in the plane z = `z` (normal +Z, towards the camera) covering x ≤ 0 of the view:
/// its edge x = 0 is the line the image's left half ends at.
fn left_half(z: f32) -> MeshData {
    MeshData {
        positions: vec![[0.0, -100.0, z], [0.0, 100.0, z], [-100.0, 0.0, z]],
        normals: Some(vec![[0.0, 0.0, 1.0]; 3]),
        indices: vec![0, 1, 2],
        material: 0,
        ..Default::default()
    }
}

fn scene(dir: &Path, name: &str, meshes: Vec<MeshData>, material: MaterialData) -> PathBuf {
    let spec = SceneSpec { meshes, materials: vec![material], ..Default::default() };
    let path = dir.join(name);
    write_glb(&spec, &path).expect("write test scene");
    path
}

/// Every channel of an EXR by name, and its width.
fn channels(path: &Path) -> (usize, BTreeMap<String, Vec<f32>>) {
    use exr::prelude::*;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let layer = image.layer_data;
    let w = layer.size.width();
    let map = layer
        .channel_data
        .list
        .iter()
        .map(|c| (c.name.to_string(), c.sample_data.values_as_f32().collect::<Vec<f32>>()))
        .collect();
    (w, map)
}

fn sky() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/sky.hdr").to_string_lossy().into_owned()
}

#[test]
fn alpha_is_the_fraction_of_samples_that_hit_and_transparent_leaves_the_map_out() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let s = scene(d, "half.glb", vec![left_half(-2.0)], MaterialData::phong("grey", [0.5; 3], [0.0; 3], 1.0));
    let s = s.to_string_lossy().into_owned();
    // An odd width: the middle column straddles the edge x = 0, at half the pixel.
    let (w, spp) = (9usize, 16u32);
    let spp_s = spp.to_string();
    let mut args = vec!["render", &s, "--width", "9", "--height", "6", "--spp", &spp_s];
    let sky = sky();
    args.extend(VIEW);
    args.extend(["--env", &sky, "--max-depth", "2"]);
    let with = |extra: &[&str], out: &str| {
        let mut a = args.clone();
        a.extend(extra);
        a.extend(["-o", out]);
        ok(&run(&a, d));
        channels(&d.join(out)).1
    };
    let plain = with(&[], "plain.exr");
    let clear = with(&["--transparent"], "clear.exr");
    let a = &plain["A"];
    assert_eq!(a, &clear["A"], "--transparent changes no hit");
    let mid = w / 2;
    for (i, &alpha) in a.iter().enumerate() {
        let x = i % w;
        match x.cmp(&mid) {
            std::cmp::Ordering::Less => assert_eq!(alpha, 1.0, "pixel {i}"),
            std::cmp::Ordering::Greater => assert_eq!(alpha, 0.0, "pixel {i}"),
            std::cmp::Ordering::Equal => {
                // A count of hits over the samples: exactly k/16; Sobol's first dimension puts
                // exactly half of 16 samples in each half of the pixel.
                let k = alpha * spp as f32;
                assert_eq!(k, k.round(), "pixel {i}: A = {alpha}");
                assert_eq!(alpha, 0.5, "pixel {i}");
            }
        }
        for c in ["R", "G", "B"] {
            let (p, t) = (plain[c][i], clear[c][i]);
            match x.cmp(&mid) {
                // Where every camera ray hits, --transparent changes no bit.
                std::cmp::Ordering::Less => assert_eq!(p.to_bits(), t.to_bits(), "{c} of pixel {i}"),
                std::cmp::Ordering::Greater => assert!(t == 0.0 && p > 0.0, "{c} of pixel {i}: {t} (map {p})"),
                std::cmp::Ordering::Equal => assert!(t < p && t > 0.0, "{c} of pixel {i}: {t} of {p}"),
            }
        }
    }
    // Without --aov, no layer besides R, G, B, A.
    assert_eq!(plain.keys().map(String::as_str).collect::<Vec<_>>(), ["A", "B", "G", "R"]);
}

#[test]
fn albedo_normal_depth_and_position_of_a_plane_are_exact() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let m = MaterialData::phong("plastic", [0.5, 0.25, 0.125], [0.25; 3], 20.0);
    let s = scene(d, "plane.glb", vec![left_half(-2.0)], m);
    let s = s.to_string_lossy().into_owned();
    let mut args = vec!["render", &s, "--width", "32", "--height", "24", "--spp", "32", "--uniform-env"];
    args.extend(VIEW);
    args.extend(["--aov", "albedo,normal,depth,position,variance,spp", "-o", "a.exr"]);
    ok(&run(&args, d));
    let (w, ch) = channels(&d.join("a.exr"));
    let names: Vec<&str> = ch.keys().map(String::as_str).collect();
    for n in ["albedo.R", "normal.X", "depth.Z", "position.Z", "variance.G", "spp.Y"] {
        assert!(names.contains(&n), "{n} in {names:?}");
    }
    // The file's ρd + ρs, as the loader builds the BRDF.
    let scene = embrace::scene::Scene::load(&d.join("plane.glb")).expect("load");
    let phong = scene.materials[0].phong_at(None);
    let rho = phong.rho_d() + phong.rho_s();
    let half_tan = 20f32.to_radians().tan();
    for (i, &alpha) in ch["A"].iter().enumerate() {
        let (x, y) = (i % w, i / w);
        assert_eq!(ch["spp.Y"][i], 32.0);
        if x >= w / 2 {
            // The uniform sky seen: albedo its radiance clamped (1), normal 0, depth and position 0.
            assert_eq!(alpha, 0.0);
            assert_eq!([ch["albedo.R"][i], ch["albedo.G"][i], ch["albedo.B"][i]], [1.0; 3], "pixel {i}");
            assert_eq!([ch["normal.X"][i], ch["normal.Y"][i], ch["normal.Z"][i]], [0.0; 3], "pixel {i}");
            assert_eq!((ch["depth.Z"][i], ch["position.Z"][i]), (0.0, 0.0), "pixel {i}");
            continue;
        }
        assert_eq!(alpha, 1.0, "pixel {i}");
        assert_eq!([ch["albedo.R"][i], ch["albedo.G"][i], ch["albedo.B"][i]], rho.to_array(), "pixel {i}");
        assert_eq!([ch["normal.X"][i], ch["normal.Y"][i], ch["normal.Z"][i]], [0.0, 0.0, 1.0], "pixel {i}");
        assert!((ch["position.Z"][i] + 2.0).abs() < 1e-5, "pixel {i}: z {}", ch["position.Z"][i]);
        // The distance to z = −2 through the pixel's centre, 2 / cos θ (the mean over the pixel
        // differs from it in the second order only).
        let sx = (2.0 * (x as f32 + 0.5) / w as f32 - 1.0) * half_tan * (32.0 / 24.0);
        let sy = (1.0 - 2.0 * (y as f32 + 0.5) / 24.0) * half_tan;
        let expect = 2.0 * (1.0 + sx * sx + sy * sy).sqrt();
        assert!((ch["depth.Z"][i] - expect).abs() < 1e-3 * expect, "pixel {i}: {} vs {expect}", ch["depth.Z"][i]);
    }
    assert!((rho - Vec3::new(0.75, 0.5, 0.375)).abs().max_element() < 1e-6, "ρd + ρs = {rho}");
}

#[test]
fn a_spheres_normals_match_the_analytic_ones_at_pixel_centres() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let (c, r) = (Vec3::new(0.0, 0.0, -4.0), 1.0f32);
    let m = MaterialData::phong("white", [0.8; 3], [0.0; 3], 1.0);
    let s = scene(d, "sphere.glb", vec![uv_sphere(c, r, 128, 256, true, 0)], m);
    let s = s.to_string_lossy().into_owned();
    let n = 48usize;
    let mut args = vec!["render", &s, "--width", "48", "--height", "48", "--spp", "32", "--max-depth", "1"];
    args.extend(VIEW);
    args.extend(["--uniform-env", "--aov", "normal", "-o", "n.exr"]);
    ok(&run(&args, d));
    let (_, ch) = channels(&d.join("n.exr"));
    let half_tan = 20f32.to_radians().tan();
    let mut checked = 0;
    for y in 0..n {
        for x in 0..n {
            let sx = (2.0 * (x as f32 + 0.5) / n as f32 - 1.0) * half_tan;
            let sy = (1.0 - 2.0 * (y as f32 + 0.5) / n as f32) * half_tan;
            let dir = Vec3::new(sx, sy, -1.0).normalize();
            // The ray's hit on the analytic sphere: t² − 2t(d·c) + |c|² − r² = 0.
            let b = dir.dot(c);
            let disc = b * b - (c.length_squared() - r * r);
            if disc <= 0.0 {
                continue;
            }
            let normal = (dir * (b - disc.sqrt()) - c) / r;
            // Away from the silhouette, where the normal turns fast across a pixel.
            if normal.dot(-dir) < 0.7 {
                continue;
            }
            let i = y * n + x;
            assert_eq!(ch["A"][i], 1.0, "pixel {x},{y}");
            // The mean of unit normals over the pixel is a little shorter than 1.
            let got = Vec3::new(ch["normal.X"][i], ch["normal.Y"][i], ch["normal.Z"][i]).normalize();
            assert!((got - normal).abs().max_element() < 1e-3, "pixel {x},{y}: {got} vs {normal}");
            checked += 1;
        }
    }
    assert!(checked > 200, "only {checked} pixels checked");
}

#[test]
fn merged_partials_with_aovs_are_the_same_bits_as_one_render() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let studio = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/studio.glb");
    let studio = studio.to_string_lossy().into_owned();
    let base =
        ["render", &studio, "--width", "20", "--height", "12", "--aov", "albedo,depth,normal,position,spp,variance"];
    let with = |extra: &[&str]| {
        let mut a = base.to_vec();
        a.extend(extra);
        ok(&run(&a, d));
    };
    with(&["--spp", "8", "-o", "one.exr"]);
    with(&["--spp", "8", "--samples", "0..3", "--partial", "a.part"]);
    with(&["--spp", "8", "--samples", "3..8", "--partial", "b.part"]);
    ok(&run(&["merge", "a.part", "b.part", "-o", "merged.exr"], d));
    let (one, merged) = (channels(&d.join("one.exr")).1, channels(&d.join("merged.exr")).1);
    assert_eq!(one.len(), 4 + 3 + 3 + 1 + 3 + 3 + 1, "{:?}", one.keys());
    for (name, v) in &one {
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(v), bits(&merged[name]), "channel {name}");
    }
    // A render resumed from a part with AOVs ends with the same bits too.
    std::fs::copy(d.join("a.part"), d.join("ck.part")).expect("copy");
    with(&["--spp", "8", "--resume", "ck.part", "-o", "resumed.exr"]);
    let resumed = channels(&d.join("resumed.exr")).1;
    for (name, v) in &one {
        assert!(v.iter().zip(&resumed[name]).all(|(a, b)| a.to_bits() == b.to_bits()), "channel {name} resumed");
    }
    // The AOVs are in the identity: a part without them does not merge with one that has them.
    ok(&run(
        &[
            "render",
            &studio,
            "--width",
            "20",
            "--height",
            "12",
            "--spp",
            "8",
            "--samples",
            "3..8",
            "--partial",
            "c.part",
        ],
        d,
    ));
    let o = run(&["merge", "a.part", "c.part", "-o", "bad.exr"], d);
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("aov"));
}

#[test]
fn an_unknown_aov_name_is_exit_2_with_one_line_and_no_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let o = run(&["render", "no-such-scene.glb", "--aov", "albedo,shadows", "-o", "x.exr"], d);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("shadows") && err.contains("albedo, normal, depth, position, variance, spp"), "{err}");
    assert_eq!(std::fs::read_dir(d).expect("dir").count(), 0, "no file is left");
    // Layers go into an EXR only.
    let studio = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/studio.glb");
    let o = run(&["render", &studio.to_string_lossy(), "--aov", "depth", "-o", "x.png"], d);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(std::fs::read_dir(d).expect("dir").count(), 0, "no file is left");
}
