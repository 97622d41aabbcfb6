//! Adaptive sampling to a noise threshold (issue 17): the stopping rule's bias against an exact
//! reference (far below T, with enough pixels that a bias of T/10 would be caught), determinism
//! for any thread count, `--time` against the cap it reached, checkpoint/resume, and the command
//! line (the spp map, the stats, the refusals).
//!
//! Run: `cargo test --features obvhs --test adaptive -- --nocapture` prints the figures.

mod common;

use std::f64::consts::PI;
use std::path::Path;
use std::process::{Command, Output};

use embrace::accel::{self, Backend};
use embrace::choice::Pick;
use embrace::env::{Environment, Mapping};
use embrace::film::Sums;
use embrace::integrator::{Adaptive, Budget, Flow, Integrator, Settings, Strategy, Work};
use embrace::job::{EnvironmentOptions, ImageOptions, MethodOptions, RenderJob, RenderOptions};
use embrace::sampling::SamplerKind;
use embrace::scene::procedural::{ground, write_glb, MaterialData, SceneSpec};
use embrace::scene::Scene;
use embrace::{luminance, Rgb};
use glam::Vec3;

/// A diffuse plane (albedo `rho`) filling the view from above, written and loaded.
fn plane(rho: f32) -> (tempfile::TempDir, Scene) {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("plane.glb");
    let spec = SceneSpec {
        meshes: vec![ground(Vec3::ZERO, 1.5, 0)],
        materials: vec![MaterialData::phong("diffuse", [rho; 3], [0.0; 3], 0.0)],
        camera: Some((Vec3::new(0.0, 2.0, 0.0), Vec3::ZERO, 40.0)),
        environment: None,
    };
    write_glb(&spec, &path).expect("write scene");
    let scene = Scene::load(&path).expect("load");
    (dir, scene)
}

/// Lat-long texels of `f` at the texel centres (SPEC section 3's direction formula).
fn texels(w: usize, h: usize, f: impl Fn(Vec3) -> Rgb) -> Vec<Rgb> {
    let mut t = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let phi = 2.0 * std::f32::consts::PI * (x as f32 + 0.5) / w as f32;
            let theta = std::f32::consts::PI * (y as f32 + 0.5) / h as f32;
            t.push(f(Vec3::new(phi.sin() * theta.sin(), theta.cos(), -phi.cos() * theta.sin())));
        }
    }
    t
}

/// Exact luminance irradiance on a +Y plane under a nearest-texel lat-long map (H even).
fn plane_irradiance(w: usize, h: usize, texels: &[Rgb]) -> f64 {
    (0..h / 2)
        .map(|y| {
            let (t0, t1) = (PI * y as f64 / h as f64, PI * (y + 1) as f64 / h as f64);
            let k = 2.0 * PI / w as f64 * (t1.sin().powi(2) - t0.sin().powi(2)) / 2.0;
            texels[y * w..(y + 1) * w].iter().map(|&t| luminance(t) as f64).sum::<f64>() * k
        })
        .sum()
}

fn settings(scene: &Scene, size: u32, cap: u32, strategy: Strategy, sampler: SamplerKind, t: f64) -> Settings {
    let camera = scene.camera(None, 1.0).expect("camera");
    Settings {
        strategy,
        sampler,
        threads: 2,
        adaptive: Some(Adaptive { threshold: t }),
        ..Settings::new(camera, size, size, if matches!(sampler, SamplerKind::Stratified) { 16 } else { cap })
    }
}

/// The exact sums of an adaptive render capped at `cap` samples.
fn sums(scene: &Scene, env: &Environment, s: Settings, cap: u32) -> Sums {
    let acc = accel::build(scene, Backend::default()).expect("accel");
    let it = Integrator::new(scene, acc.as_ref(), env, s).expect("integrator");
    let done = it.run_from(Work::Samples { first: 0, end: cap }, None, &|_| {}, &mut |_| Flow::Continue);
    let done = done.expect("render");
    assert_eq!(done.invalid_samples, 0);
    done.sums
}

/// The bias of the stopping rule: the mean luminance over all pixels of an adaptive render of a
/// plane with an analytic value, against that value, in units of its own standard error (the
/// pixels are independent, so their variances of the mean add); the pooled standard error must be
/// small enough that a bias of T/10 would be a 4σ departure, so that the test can fail.
fn bias_case(what: &str, w: usize, h: usize, tex: Vec<Rgb>, strategy: Strategy, sampler: SamplerKind, t: f64) {
    let rho = 0.8;
    let exact = rho / PI * plane_irradiance(w, h, &tex);
    let env = Environment::from_texels(w, h, tex, Mapping::LatLong, 1.0, 0.0).expect("map");
    let (_dir, scene) = plane(rho as f32);
    let (size, cap) = (64, 1024);
    let s = sums(&scene, &env, settings(&scene, size, cap, strategy, sampler, t), cap);
    let n = s.pixels.len() as f64;
    let mean = s.pixels.iter().map(|p| p.luminance_mean()).sum::<f64>() / n;
    let se = (s.pixels.iter().map(|p| p.luminance_variance_of_mean()).sum::<f64>()).sqrt() / n;
    let summary = Adaptive { threshold: t }.summary(&s);
    let counts: std::collections::BTreeSet<u32> = s.pixels.iter().map(|p| p.count).collect();
    let rel_bias = (mean - exact) / exact;
    eprintln!(
        "{what} T = {t}: mean {mean:.6} vs exact {exact:.6}: relative bias {rel_bias:+.2e} = {:+.2} σ (σ = {:.2e} relative, T/10 = {:.0e}); mean spp {:.1}, counts {counts:?}, {} of {} converged",
        (mean - exact) / se,
        se / exact,
        t / 10.0,
        summary.mean_spp,
        summary.pixels_converged,
        summary.pixels
    );
    // Control: uniform sampling at about the same spp, the same way measured.
    let uniform_spp = (summary.mean_spp.round() as u32).div_ceil(16) * 16;
    let u = sums(
        &scene,
        &env,
        Settings { adaptive: None, spp: uniform_spp, ..settings(&scene, size, cap, strategy, sampler, t) },
        uniform_spp,
    );
    let um = u.pixels.iter().map(|p| p.luminance_mean()).sum::<f64>() / n;
    let use_ = (u.pixels.iter().map(|p| p.luminance_variance_of_mean()).sum::<f64>()).sqrt() / n;
    eprintln!(
        "  uniform at {uniform_spp} spp: relative bias {:+.2e} = {:+.2} σ",
        (um - exact) / exact,
        (um - exact) / use_
    );
    assert!(4.0 * se <= t / 10.0 * exact, "{what}: σ {se:.2e} too large to detect a bias of T/10");
    assert!(
        (mean - exact).abs() <= 4.0 * se,
        "{what}: the adaptive mean is {:.2} σ from the exact value",
        (mean - exact) / se
    );
    // Not vacuous: the rule stopped the pixels, below the cap.
    assert!(summary.mean_spp < cap as f64 * 0.9, "{what}: nothing adaptive happened: {counts:?}");
    assert!(summary.pixels_converged as f64 >= 0.95 * n, "{what}: only {} pixels converged", summary.pixels_converged);
}

#[test]
fn the_stopping_rule_is_unbiased_far_below_t() {
    // A smooth sky (variance from the cosine and the gradient), and a small sun of 5600 over a
    // grey 0.02 (stability case 1) under mis, where a rule that stopped pixels whose samples
    // missed the sun would be biased low.
    let smooth = texels(64, 32, |d| {
        Rgb::new(0.6 + 0.3 * d.y, 0.7 + 0.2 * d.y + 0.1 * d.x, 0.9 - 0.1 * d.z).max(Rgb::splat(0.05))
    });
    bias_case("smooth sky, env/random", 64, 32, smooth.clone(), Strategy::Env, SamplerKind::Random, 0.05);
    bias_case("smooth sky, bsdf/sobol", 64, 32, smooth, Strategy::Bsdf, SamplerKind::Sobol, 0.01);
    let (w, h) = (256, 128);
    let mut sun = vec![Rgb::splat(0.02); w * h];
    for y in 40..42 {
        for x in 64..66 {
            sun[y * w + x] = Rgb::splat(5600.0);
        }
    }
    bias_case("small sun, mis/random", w, h, sun.clone(), Strategy::Mis, SamplerKind::Random, 0.05);
    bias_case("small sun, mis/stratified", w, h, sun, Strategy::Mis, SamplerKind::Stratified, 0.05);
}

#[test]
fn adaptive_images_are_the_same_bits_for_any_thread_count_and_under_time() {
    for sampler in [SamplerKind::Sobol, SamplerKind::Random, SamplerKind::Stratified] {
        let render = RenderOptions {
            method: MethodOptions { sampler: Pick::Fixed(sampler), ..Default::default() },
            noise_threshold: Some(0.05),
            ..Default::default()
        };
        let image = ImageOptions::new(24, 16);
        let job =
            RenderJob::load(Path::new(&studio()), &image, &EnvironmentOptions::default(), &render, Budget::Spp(256))
                .expect("job");
        let acc = job.accel().expect("accel");
        let run = |threads: usize, end: u32| {
            let it = job.integrator(acc.as_ref(), Settings { threads, ..job.settings.clone() }).expect("integrator");
            let done = it.run_from(Work::Samples { first: 0, end }, None, &|_| {}, &mut |_| Flow::Continue);
            done.expect("render").sums
        };
        let two = run(2, 256);
        assert!(two == run(1, 256), "{sampler}: threads 1 and 2 differ");
        let counts: std::collections::BTreeSet<u32> = two.pixels.iter().map(|p| p.count).collect();
        eprintln!("{sampler}: counts {counts:?}");
        assert!(counts.len() >= 3, "{sampler}: no pixel stopped early");
        // A time budget stops at some count N; the image is the one capped at N.
        let it = job.integrator(acc.as_ref(), job.settings.clone()).expect("integrator");
        let timed = it.run(Budget::Seconds(0.05), &|_| {}).expect("timed");
        assert_eq!(timed.rendered.film, run(2, timed.spp).film(), "{sampler}: --time reached {} spp", timed.spp);
    }
}

fn run(args: &[&str], cwd: &Path) -> Output {
    Command::new(common::bin()).args(args).current_dir(cwd).output().expect("run embrace")
}

fn studio() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/studio.glb").to_string_lossy().into_owned()
}

fn small<'a>(scene: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut a = vec!["render", scene, "--width", "24", "--height", "16", "--quiet", "--threads", "2"];
    a.extend_from_slice(extra);
    a
}

#[test]
fn cli_writes_the_spp_map_and_stats_and_resumes_to_the_same_image() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let scene = studio();
    let full = small(
        &scene,
        &["--spp", "256", "--noise-threshold", "0.05", "-o", "a.exr", "--spp-map", "m.exr", "--stats", "a.json"],
    );
    let o = run(&full, d);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stats: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("a.json")).expect("stats")).expect("json");
    let a = &stats["adaptive"];
    assert_eq!(a["threshold"], 0.05);
    let (w, h, map) = embrace::film::read_exr(&d.join("m.exr")).expect("spp map");
    assert_eq!((w, h), (24, 16));
    let mean = map.iter().map(|p| p.x as f64).sum::<f64>() / map.len() as f64;
    assert!((mean - a["mean_spp"].as_f64().expect("mean_spp")).abs() < 1e-9);
    assert!(map.iter().all(|p| p.x == p.y && p.y == p.z && p.x >= 16.0 && p.x <= 256.0));
    assert!(map.iter().any(|p| p.x < 256.0) && stats["spp"] == 256, "{stats}");
    assert!(a["pixels_converged"].as_u64().expect("converged") > 0);

    // Stopped at 48 samples (mid-pass for sobol), resumed to 256: the same image.
    let part = small(&scene, &["--spp", "48", "--noise-threshold", "0.05", "--partial", "p.part"]);
    assert!(run(&part, d).status.success());
    let resumed = small(&scene, &["--spp", "256", "--noise-threshold", "0.05", "--resume", "p.part", "-o", "b.exr"]);
    let o = run(&resumed, d);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    common::assert_same_image(&d.join("a.exr"), &d.join("b.exr"), "resumed adaptive render");
    // Another threshold is another render: refused.
    let other = small(&scene, &["--spp", "256", "--noise-threshold", "0.1", "--resume", "p.part", "-o", "c.exr"]);
    assert_eq!(run(&other, d).status.code(), Some(2));
}

#[test]
fn cli_refuses_what_adaptive_sampling_cannot_do() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let scene = studio();
    for (extra, says) in [
        (&["--samples", "16..32", "--partial", "x.part"][..], "cannot be split by sample ranges"),
        (&["--spp", "64", "--noise-threshold", "0"][..], "(0, 1]"),
        (&["--spp", "64", "--noise-threshold", "-1"][..], "(0, 1]"),
        (&["--spp", "40", "--sampler", "stratified"][..], "multiple of 16"),
    ] {
        let mut a = small(&scene, extra);
        if !extra.contains(&"--noise-threshold") {
            a.extend(["--noise-threshold", "0.05"]);
        }
        a.extend(["-o", "x.exr"]);
        let o = run(&a, d);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {err}");
        assert!(err.contains(says) && err.lines().count() == 1, "{extra:?}: {err}");
        assert!(!d.join("x.exr").exists());
    }
    // --samples 0..B is the whole render from its start: allowed.
    let a = small(&scene, &["--samples", "0..32", "--noise-threshold", "0.05", "--partial", "y.part"]);
    assert!(run(&a, d).status.success());
}
