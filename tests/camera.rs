//! The camera from the command line (`--eye/--target/--up/--fov`), orthographic glTF cameras and
//! the default three-quarter framing, checked on images whose answer is known in closed form.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use embrace::integrator::Budget;
use embrace::job::{EnvironmentOptions, ImageOptions, RenderJob, RenderOptions};
use embrace::scene::procedural::{glb_bytes, ground, to_gltf, uv_sphere, Maps, MaterialData, SceneSpec};
use glam::Vec3;

fn run(args: &[&str], cwd: &Path) -> Output {
    Command::new(common::bin()).args(args).current_dir(cwd).output().expect("run embrace")
}

/// A material that only emits radiance `rgb` (black otherwise), so that a pixel reads it where a
/// camera ray meets it and 0 against the black sky.
fn glowing(name: &str, rgb: [f32; 3]) -> MaterialData {
    let mut m = MaterialData::phong(name, [0.0; 3], [0.0; 3], 0.0);
    m.maps = Maps { emissive_factor: rgb, ..Maps::default() };
    m
}

/// Writes `spec` as a .glb, with its camera (if any) made orthographic of half-height `ymag`.
fn write(dir: &Path, name: &str, spec: &SceneSpec, ymag: Option<f32>) -> PathBuf {
    let (mut json, bin) = to_gltf(spec);
    if let Some(ymag) = ymag {
        json["cameras"] = serde_json::json!([{"type": "orthographic",
            "orthographic": {"xmag": ymag, "ymag": ymag, "znear": 0.01, "zfar": 100.0}}]);
    }
    let path = dir.join(name);
    std::fs::write(&path, glb_bytes(&json, &bin)).expect("write scene");
    path
}

/// Renders `scene` (black sky) with `image`'s size and camera flags; the pixels' red channel.
fn render(scene: &Path, image: ImageOptions) -> Vec<f32> {
    render_rgb(scene, image).iter().map(|p| p.x).collect()
}

/// [`render`], every channel.
fn render_rgb(scene: &Path, image: ImageOptions) -> Vec<Vec3> {
    let env = EnvironmentOptions { uniform: true, scale: Some(0.0), ..Default::default() };
    let job = RenderJob::load(scene, &image, &env, &RenderOptions::default(), Budget::Spp(16)).expect("job");
    let accel = job.accel().expect("accel");
    let done = job.render(accel.as_ref(), &|_| {}).expect("render");
    done.rendered.film.pixels.clone()
}

/// The image area (in pixels) that a glowing object covers: the sum of its pixels' values.
fn covered(pixels: &[f32]) -> f64 {
    pixels.iter().map(|&v| f64::from(v)).sum()
}

#[test]
fn an_orthographic_camera_sees_spheres_at_any_distance_at_one_size() {
    let dir = tempfile::tempdir().expect("tempdir");
    let size = 64u32;
    // A sphere of radius 1 seen by a window of half-height 2 fills a disk of radius size/4.
    let expect = std::f64::consts::PI * (f64::from(size) / 4.0).powi(2);
    let mut areas = Vec::new();
    for distance in [3.0f32, 30.0] {
        let spec = SceneSpec {
            meshes: vec![uv_sphere(Vec3::ZERO, 1.0, 48, 96, true, 0)],
            materials: vec![glowing("glow", [1.0; 3])],
            camera: Some((Vec3::new(0.0, 0.0, distance), Vec3::ZERO, 40.0)),
            ..Default::default()
        };
        let ortho = write(dir.path(), "ortho.glb", &spec, Some(2.0));
        let area = covered(&render(&ortho, ImageOptions::new(size, size)));
        // The tessellated disk is a little smaller than the circle; its edge pixels are means.
        assert!((area - expect).abs() < 0.02 * expect, "distance {distance}: area {area}, expected {expect}");
        areas.push(area);
        // The same file as a perspective camera: its disk shrinks with distance.
        let persp = write(dir.path(), "persp.glb", &spec, None);
        let d = f64::from(distance);
        let half = (20f64.to_radians()).tan() * d;
        let p = covered(&render(&persp, ImageOptions::new(size, size)));
        let expect_p = std::f64::consts::PI * (f64::from(size) / 2.0 / half).powi(2) * (d * d / (d * d - 1.0));
        assert!((p - expect_p).abs() < 0.05 * expect_p, "perspective at {distance}: {p} against {expect_p}");
    }
    assert!((areas[0] - areas[1]).abs() < 0.005 * expect, "{areas:?}");
}

#[test]
fn eye_and_target_replace_the_files_camera() {
    let dir = tempfile::tempdir().expect("tempdir");
    // The file's camera looks away from the sphere (at an empty sky); --eye/--target look at it.
    let spec = SceneSpec {
        meshes: vec![uv_sphere(Vec3::ZERO, 1.0, 24, 48, true, 0)],
        materials: vec![glowing("glow", [1.0; 3])],
        camera: Some((Vec3::new(0.0, 0.0, 5.0), Vec3::new(0.0, 0.0, 10.0), 40.0)),
        ..Default::default()
    };
    let scene = write(dir.path(), "away.glb", &spec, None);
    assert_eq!(covered(&render(&scene, ImageOptions::new(32, 32))), 0.0);
    let look = |fov: Option<f32>| ImageOptions {
        eye: Some(Vec3::new(0.0, 0.0, 5.0)),
        target: Some(Vec3::ZERO),
        fov,
        ..ImageOptions::new(32, 32)
    };
    let wide = covered(&render(&scene, look(None)));
    let narrow = covered(&render(&scene, look(Some(30.0))));
    // The disk's radius in pixels goes as 1/tan(fov/2).
    let ratio = narrow / wide;
    let expect = (20f64.to_radians().tan() / 15f64.to_radians().tan()).powi(2);
    assert!(
        wide > 10.0 && (ratio / expect - 1.0).abs() < 0.1,
        "wide {wide}, narrow {narrow}: {ratio} against {expect}"
    );
}

#[test]
fn the_default_framing_shows_three_faces_of_a_box() {
    let dir = tempfile::tempdir().expect("tempdir");
    // Quads glowing red, green and blue on the +x, +y and +z faces of a box and black ones on
    // the others: a view from +x, +y, +z above sees all three colours (one from +Z only blue).
    let mut meshes = Vec::new();
    let faces = [Vec3::X, Vec3::Y, Vec3::Z, Vec3::NEG_X, Vec3::NEG_Y, Vec3::NEG_Z];
    for (i, n) in faces.into_iter().enumerate() {
        let mut q = ground(Vec3::ZERO, 1.0, i.min(3));
        // `ground` is the y = 0 plane facing +Y: turn it to face n and push it out by 1.
        let rot = glam::Quat::from_rotation_arc(Vec3::Y, n);
        for p in q.positions.iter_mut() {
            *p = (rot * Vec3::from_array(*p) + n).to_array();
        }
        if let Some(ns) = q.normals.as_mut() {
            for v in ns.iter_mut() {
                *v = (rot * Vec3::from_array(*v)).to_array();
            }
        }
        meshes.push(q);
    }
    let materials = vec![
        glowing("x", [1.0, 0.0, 0.0]),
        glowing("y", [0.0, 1.0, 0.0]),
        glowing("z", [0.0, 0.0, 1.0]),
        MaterialData::phong("dark", [0.0; 3], [0.0; 3], 0.0),
    ];
    let spec = SceneSpec { meshes, materials, ..Default::default() };
    let scene = write(dir.path(), "box.glb", &spec, None);
    let job = RenderJob::load(
        &scene,
        &ImageOptions::new(8, 8),
        &EnvironmentOptions::default(),
        &RenderOptions::default(),
        Budget::Spp(1),
    )
    .expect("job");
    let c = job.settings.camera;
    assert!(c.position.x > 1.0 && c.position.y > 1.0 && c.position.z > 1.0, "{c:?}");
    let pixels = render_rgb(&scene, ImageOptions::new(48, 48));
    let share = |c: usize| pixels.iter().map(|p| f64::from(p[c])).sum::<f64>() / (48.0 * 48.0);
    let shares = [share(0), share(1), share(2)];
    assert!(shares.iter().all(|&s| s > 0.05), "each of +x, +y, +z shows: {shares:?}");
}

#[test]
fn bad_camera_flags_are_input_errors() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/furnace.glb");
    let scene = scene.to_str().expect("utf-8");
    let base = ["render", scene, "--width", "8", "--height", "8", "--spp", "1", "-o", "x.exr", "--quiet"];
    let cases: &[(&[&str], &str)] = &[
        (&["--eye", "0,0,5"], "--target"),
        (&["--target", "0,0,0"], "--eye"),
        (&["--eye", "0,0,5", "--target", "0,0,5"], "differ"),
        (&["--eye", "0,5,0", "--target", "0,0,0"], "up"),
        (&["--eye", "0,0", "--target", "0,0,0"], "X,Y,Z"),
        (&["--eye", "0,0,nan", "--target", "0,0,0"], "finite"),
        (&["--eye", "0,0,5", "--target", "0,0,0", "--fov", "180"], "--fov"),
        (&["--fov", "0"], "--fov"),
        (&["--eye", "0,0,5", "--target", "0,0,0", "--camera", "0"], "--camera"),
        (&["--up", "0,1,0"], "--eye"),
    ];
    for (extra, says) in cases {
        let mut args = base.to_vec();
        args.extend_from_slice(extra);
        let out = run(&args, dir.path());
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{extra:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{extra:?}: {err}");
        assert!(err.contains(says), "{extra:?} should mention {says}: {err}");
        assert!(!dir.path().join("x.exr").exists(), "{extra:?} left its output");
    }
    let ok = run(
        &[&base[..], &["--eye", "2,1,3", "--target", "0,0,0", "--up", "0,1,0", "--fov", "30"]].concat(),
        dir.path(),
    );
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
}
