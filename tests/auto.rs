//! `--strategy auto --sampler auto` (issue 17) on the stability suite's failure cases: the pilots
//! must never choose a method that fails there — bsdf under a small sun (case 1), env on a
//! near-mirror (case 2) — although a failing method's short pilot shows a LOW variance. Also: the
//! command line names the choice in the summary and the stats, and refuses what auto cannot do.
//!
//! Run: `cargo test --features obvhs --test auto -- --nocapture` prints the pilots.

mod common;

use std::path::Path;
use std::process::Command;

use embrace::auto::{self, Choice};
use embrace::choice::Pick;
use embrace::integrator::{Budget, Strategy};
use embrace::job::{EnvironmentOptions, ImageOptions, MethodOptions, RenderJob, RenderOptions};
use embrace::scene::procedural::{ground, write_glb, write_latlong_hdr, MaterialData, SceneSpec};
use glam::Vec3;

/// A plane of `material` (half-side `half`) seen from `eye`, under the map `f`, written to `dir`.
fn case(
    dir: &Path,
    material: MaterialData,
    half: f32,
    eye: Vec3,
    map: (u32, u32, &dyn Fn(Vec3) -> Vec3),
) -> [String; 2] {
    let scene = dir.join("plane.glb");
    let spec = SceneSpec {
        meshes: vec![ground(Vec3::ZERO, half, 0)],
        materials: vec![material],
        camera: Some((eye, Vec3::ZERO, 40.0)),
        environment: None,
    };
    write_glb(&spec, &scene).expect("scene");
    let hdr = dir.join("map.hdr");
    write_latlong_hdr(&hdr, map.0, map.1, map.2).expect("map");
    [scene.to_string_lossy().into_owned(), hdr.to_string_lossy().into_owned()]
}

/// Stability case 1: a diffuse plane from above, grey 0.02 sky with a 2×2-texel sun of 5600 in a
/// 256×128 map; with `tiny`, one texel of a 512×256 map 16× as bright (the same power in a
/// sixteenth of the solid angle: bsdf's short pilot then mostly misses it altogether).
fn small_sun(dir: &Path, tiny: bool) -> [String; 2] {
    let (w, h, texels, radiance) = if tiny { (512, 256, 1.0, 89_600.0) } else { (256, 128, 2.0, 5600.0) };
    let (x0, y0) = (64.0 * w as f32 / 256.0, 40.0 * h as f32 / 128.0);
    let sun = |d: Vec3| {
        let phi = d.x.atan2(-d.z).rem_euclid(std::f32::consts::TAU);
        let x = (phi / std::f32::consts::TAU * w as f32).floor();
        let y = (d.y.clamp(-1.0, 1.0).acos() / std::f32::consts::PI * h as f32).floor();
        if (x0..x0 + texels).contains(&x) && (y0..y0 + texels).contains(&y) {
            Vec3::splat(radiance)
        } else {
            Vec3::splat(0.02)
        }
    };
    let diffuse = MaterialData::phong("diffuse", [0.8; 3], [0.0; 3], 0.0);
    case(dir, diffuse, 1.5, Vec3::new(0.0, 2.0, 0.0), (w, h, &sun))
}

/// Stability case 2: a near-mirror Phong plane (n = 10⁴) under a smooth sky.
fn near_mirror(dir: &Path) -> [String; 2] {
    let sky = |d: Vec3| {
        Vec3::new(0.6 + 0.3 * d.y, 0.7 + 0.2 * d.y + 0.1 * d.x, 0.9 + 0.1 * d.y - 0.1 * d.z).max(Vec3::splat(0.05))
    };
    let mirror = MaterialData::phong("mirror", [0.0; 3], [0.9; 3], 1e4);
    case(dir, mirror, 20.0, Vec3::new(0.0, 1.0, 2.0), (64, 32, &sky))
}

fn choose(files: &[String; 2], budget: Budget) -> Choice {
    let render = RenderOptions {
        method: MethodOptions { strategy: Pick::Auto, sampler: Pick::Auto, ..Default::default() },
        ..Default::default()
    };
    let env = EnvironmentOptions { env: Some(files[1].clone().into()), ..Default::default() };
    let job = RenderJob::load(Path::new(&files[0]), &ImageOptions::new(64, 64), &env, &render, budget).expect("job");
    let acc = job.accel().expect("accel");
    let c = auto::choose(&job, acc.as_ref(), &job.settings, job.auto, budget).expect("pilots");
    for p in &c.pilots {
        eprintln!(
            "  {:<5} {:<10} {:.4} s  relMSE {:.3e}  mean {:.4} ± {:.1e}  guard z {:>8}  score {:.3e}{}",
            p.strategy.name(),
            p.sampler.name(),
            p.seconds,
            p.rel_mse,
            p.mean,
            p.se,
            p.guard_z.map(|z| format!("{z:.1}")).unwrap_or_default(),
            p.score,
            p.disqualified.as_ref().map(|d| format!("  OUT: {d}")).unwrap_or_default()
        );
    }
    eprintln!("  {}", c.describe());
    c
}

#[test]
fn auto_never_picks_a_failing_method_on_the_stability_cases() {
    let dir = tempfile::tempdir().expect("tempdir");
    let budgets = [Budget::Spp(16), Budget::Spp(64), Budget::Spp(256), Budget::Seconds(0.2), Budget::Seconds(0.5)];
    for budget in budgets {
        eprintln!("{budget:?}:");
        let tiny = choose(&small_sun(dir.path(), true), budget);
        assert_ne!(tiny.strategy, Strategy::Bsdf, "tiny sun, {budget:?}: bsdf chosen");
        let bsdf = tiny.pilots.iter().find(|p| p.strategy == Strategy::Bsdf).expect("bsdf pilot");
        // bsdf's pilot either misses the tiny sun — quiet and dark, so that it would win on
        // variance alone, and the guard must refuse it — or catches it once or twice and must
        // lose by far on its variance. Which happens is one draw of the sample streams, hardly
        // five (the budgets' pilots share seeds and pixels): the one-path loop's streams missed
        // the sun (the guard refused bsdf in at least 3 of 5 budgets); the batched loop's catch
        // it (bsdf 8.8 ± 8.7 against mis 1.595 at 16 spp, score 37 against 1e-10).
        let chosen =
            tiny.pilots.iter().find(|p| (p.strategy, p.sampler) == (tiny.strategy, tiny.sampler)).expect("chosen");
        if bsdf.disqualified.is_none() {
            assert!(
                bsdf.score > 100.0 * chosen.score,
                "tiny sun: bsdf's pilot was neither refused nor far worse: {bsdf:?}"
            );
        }
        let sun = choose(&small_sun(dir.path(), false), budget);
        assert_ne!(sun.strategy, Strategy::Bsdf, "small sun, {budget:?}: bsdf chosen");
        // Not luck: bsdf's pilot either missed the sun — dark and quiet — and the guard refused it,
        // or caught it in a few samples and showed its huge variance.
        let bsdf = sun.pilots.iter().find(|p| p.strategy == Strategy::Bsdf).expect("bsdf pilot");
        let chosen =
            sun.pilots.iter().find(|p| (p.strategy, p.sampler) == (sun.strategy, sun.sampler)).expect("chosen");
        assert!(
            bsdf.disqualified.is_some() || bsdf.score > 100.0 * chosen.score,
            "small sun: bsdf's pilot was neither refused nor far worse: {bsdf:?}"
        );
        let mirror = choose(&near_mirror(dir.path()), budget);
        assert_ne!(mirror.strategy, Strategy::Env, "near mirror, {budget:?}: env chosen");
        let env = mirror.pilots.iter().find(|p| p.strategy == Strategy::Env).expect("env pilot");
        assert!(
            env.score > mirror.pilots[0].score || env.disqualified.is_some(),
            "near mirror: env looked best: {env:?}"
        );
        let stages = if budget == Budget::Spp(256) { [7, 7] } else { [3, 7] };
        assert!(stages.contains(&sun.pilots.len()), "3 strategies, then (budget permitting) 4 more samplers");
    }
}

#[test]
fn cli_names_the_choice_and_refuses_splits_and_resumes() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let [scene, map] = small_sun(d, false);
    let base = ["render", &scene, "--env", &map, "--width", "32", "--height", "32", "--threads", "2"];
    let run = |extra: &[&str]| Command::new(common::bin()).args(base).args(extra).current_dir(d).output().expect("run");
    let o = run(&["--spp", "64", "--strategy", "auto", "--sampler", "auto", "-o", "a.exr", "--stats", "a.json"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("auto chose") && err.contains("(auto: "), "{err}");
    let stats: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("a.json")).expect("stats")).expect("json");
    assert_eq!(stats["auto"]["strategy"], stats["strategy"]);
    assert_eq!(stats["auto"]["sampler"], stats["sampler"]);
    assert_ne!(stats["strategy"], "bsdf");
    let pilots = stats["auto"]["pilots"].as_array().map_or(0, Vec::len);
    assert!(pilots == 3 || pilots == 7, "{pilots} pilots");
    for (extra, says) in [
        (&["--samples", "0..32", "--partial", "p.part", "--strategy", "auto"][..], "share one method"),
        (&["--spp", "64", "--sampler", "auto", "--resume", "a.json"][..], "cannot resume"),
        (&["--spp", "64", "--strategy", "sometimes"][..], "or auto"),
    ] {
        let o = run(extra);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {err}");
        assert!(err.contains(says) && err.lines().count() == 1, "{extra:?}: {err}");
    }
}
