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
use embrace::env::Filter;
use embrace::integrator::{Budget, Strategy};
use embrace::job::{EnvironmentOptions, ImageOptions, MethodOptions, RenderJob, RenderOptions};
use embrace::sampling::SamplerKind;
use embrace::scene::procedural::{ground, sphere_ground, write_glb, write_latlong_hdr, MaterialData, SceneSpec};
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

/// Stability case 1: a diffuse plane from above, grey 0.02 sky with a sun of 2×2 texels of 5600
/// in a 256×128 map; scaled by `k`, one texel of a (256k)×(128k) map of the same power (in a
/// 4k²-th of the solid angle): bsdf's short pilot then catches it with a probability of about
/// 4k² times less.
fn small_sun(dir: &Path, k: u32) -> [String; 2] {
    let (texels, radiance) = if k == 1 { (2.0, 5600.0) } else { (1.0, 5600.0 * 4.0 * (k * k) as f32) };
    let (w, h) = (256 * k, 128 * k);
    let (x0, y0) = (64.0 * k as f32, 40.0 * k as f32);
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
    choose_filtered(files, budget, Filter::default())
}

/// [`choose`] with the map looked up by `filter`.
fn choose_filtered(files: &[String; 2], budget: Budget, filter: Filter) -> Choice {
    choose_sized(files, budget, filter, (64, 64))
}

/// [`choose_filtered`] for an image of `width`×`height`.
fn choose_sized(files: &[String; 2], budget: Budget, filter: Filter, (width, height): (u32, u32)) -> Choice {
    let render = RenderOptions {
        method: MethodOptions { strategy: Pick::Auto, sampler: Pick::Auto, ..Default::default() },
        ..Default::default()
    };
    let env = EnvironmentOptions { env: Some(files[1].clone().into()), filter, ..Default::default() };
    let job =
        RenderJob::load(Path::new(&files[0]), &ImageOptions::new(width, height), &env, &render, budget).expect("job");
    let acc = job.accel().expect("accel");
    let c = auto::choose(&job, acc.as_ref(), &job.settings, job.auto, budget).expect("pilots");
    for p in &c.pilots {
        eprintln!(
            "  {:<5} {:<10} cost {:.3e} ({:.4} s)  relMSE {:.3e}  mean {:.4} ± {:.1e}  guard z {:>8}  score {:.3e}{}",
            p.strategy.name(),
            p.sampler.name(),
            p.cost,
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
    let budgets = [Budget::Spp(64), Budget::Spp(256), Budget::Seconds(0.2), Budget::Seconds(0.5)];
    let mut guarded = 0;
    for budget in budgets {
        eprintln!("{budget:?}:");
        // The guard itself: one texel of a 2048×1024 map, which bsdf's pilot misses (its pilot
        // images see the 0.02 sky alone, with no variance: a diffuse plane under a constant sky,
        // cosine-sampled). On variance alone it would win; the guard must refuse it. (Without
        // the guard this fails: bsdf is chosen.) Looked up `nearest`, so that the sun is one
        // texel wide: bilinear spreads it over 3×3 texels, which the pilot hits. A pilot of
        // 8192 rays catches the texel with a probability of about 0.005 (one of 1024×512: 0.08,
        // and one did); where one does, its variance must lose by far instead, and the guard
        // must have been needed at two budgets at least.
        let dot = choose_filtered(&small_sun(dir.path(), 8), budget, Filter::Nearest);
        let bsdf = dot.pilots.iter().find(|p| p.strategy == Strategy::Bsdf).expect("bsdf pilot");
        let mis = &dot.pilots[0];
        assert_eq!(mis.strategy, Strategy::Mis);
        if bsdf.mean < 0.1 * mis.mean {
            assert!(bsdf.score < mis.score, "dot sun, {budget:?}: a dark bsdf pilot that would not win: {bsdf:?}");
            assert!(bsdf.disqualified.is_some(), "dot sun, {budget:?}: the guard let a dark, quiet bsdf pilot through");
            guarded += 1;
        } else {
            assert!(
                bsdf.score > 100.0 * mis.score,
                "dot sun, {budget:?}: bsdf caught the sun and did not lose: {bsdf:?}"
            );
        }
        assert_ne!(dot.strategy, Strategy::Bsdf, "dot sun, {budget:?}: bsdf chosen");
        // A sun bsdf's pilot catches once or twice (one texel of 512×256): it must lose by far
        // on its variance, unless the guard refused it (bsdf 8.8 ± 8.7 against mis 1.6).
        let tiny = choose(&small_sun(dir.path(), 2), budget);
        assert_ne!(tiny.strategy, Strategy::Bsdf, "tiny sun, {budget:?}: bsdf chosen");
        let bsdf = tiny.pilots.iter().find(|p| p.strategy == Strategy::Bsdf).expect("bsdf pilot");
        let chosen =
            tiny.pilots.iter().find(|p| (p.strategy, p.sampler) == (tiny.strategy, tiny.sampler)).expect("chosen");
        assert!(
            bsdf.disqualified.is_some() || bsdf.score > 100.0 * chosen.score,
            "tiny sun: bsdf's pilot was neither refused nor far worse: {bsdf:?}"
        );
        let sun = choose(&small_sun(dir.path(), 1), budget);
        assert_ne!(sun.strategy, Strategy::Bsdf, "small sun, {budget:?}: bsdf chosen");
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
        let stages = if budget == Budget::Spp(256) { [6, 6] } else { [3, 6] };
        assert!(stages.contains(&sun.pilots.len()), "3 strategies, then (budget permitting) 3 more samplers");
        assert!(sun.skipped.is_none() && sun.pilot_cost <= auto::MAX_PILOT_SHARE * sun.budget_cost, "{sun:?}");
    }
    assert!(guarded >= 2, "the dot sun needed the guard at only {guarded} of {} budgets", budgets.len());
}

/// The sampler stage on docs/compare-auto's sphere_ground (a glossy and a matte sphere on a
/// ground, as examples/docs_scenes.rs writes it) under venice_sunset_1k.hdr at 160×120: with
/// the margin at 1.5, mis/stratified's reduced-size pilot scored 1.77× better than mis/sobol's
/// under `--time 2` and was chosen, though at full size and equal time it is 2.4× worse
/// (`auto::SAMPLER_MARGIN`). The choice is a count, not a timing: this is the same on any machine.
#[test]
fn the_sampler_stage_keeps_sobol_where_the_pilots_overstate_stratification() {
    let Some(venice) = common::asset("hdri/venice_sunset_1k.hdr") else {
        eprintln!("skipped: venice_sunset_1k.hdr is absent");
        return;
    };
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = dir.path().join("sphere_ground.glb");
    write_glb(&sphere_ground(), &scene).expect("scene");
    let files = [scene.to_string_lossy().into_owned(), venice.to_string_lossy().into_owned()];
    for budget in [Budget::Seconds(2.0), Budget::Seconds(4.0), Budget::Spp(64)] {
        eprintln!("{budget:?}:");
        let c = choose_sized(&files, budget, Filter::default(), (160, 120));
        // Its glossy copper sphere (n = 200) under the map makes product a fourth strategy.
        assert_eq!(c.pilots.len(), 7, "{budget:?}: both stages ran, product among the strategies");
        assert_eq!(c.pilots[3].strategy, Strategy::Product);
        assert_eq!((c.strategy, c.sampler), (Strategy::Mis, SamplerKind::Sobol), "{budget:?}");
    }
}

#[test]
fn a_budget_too_small_for_the_pilots_renders_mis_sobol_without_them() {
    let dir = tempfile::tempdir().expect("tempdir");
    let files = small_sun(dir.path(), 1);
    // 64×64 at 16 spp: the 3 smallest pilots (2 × 256 pixels × 16 spp each) would cost 38 % of it.
    for budget in [Budget::Spp(16), Budget::Seconds(0.01)] {
        let c = choose(&files, budget);
        assert!(c.skipped.is_some() && c.pilots.is_empty(), "{budget:?}: {c:?}");
        assert_eq!((c.strategy, c.sampler), (Strategy::Mis, embrace::sampling::SamplerKind::Sobol));
        assert!(c.pilot_cost < auto::MAX_PILOT_SHARE * c.budget_cost, "the probe alone is cheap: {c:?}");
    }
    // The same image at 32 spp runs them.
    assert!(choose(&files, Budget::Spp(32)).skipped.is_none());
}

/// SPEC §5: the same arguments and seed give the same choice and the same bytes, whatever
/// `--threads` and whatever else the machine runs (here: a thread spinning beside one run).
/// Under `--time` the choice is the same too (the count reached is not: it is a time budget).
#[test]
fn the_choice_and_the_image_are_the_same_for_any_threads_and_load() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let [scene, map] = small_sun(d, 1);
    let run = |threads: &str, extra: &[&str], out: &str, busy: bool| {
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let spinner = busy.then(|| {
            let stop = stop.clone();
            std::thread::spawn(move || {
                let mut x = 0u64;
                while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                    x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
                }
            })
        });
        let o = Command::new(common::bin())
            .args(["render", &scene, "--env", &map, "--width", "48", "--height", "40", "--threads", threads])
            .args(["--strategy", "auto", "--sampler", "auto", "--quiet", "-o", &format!("{out}.exr")])
            .args(["--stats", &format!("{out}.json")])
            .args(extra)
            .current_dir(d)
            .output()
            .expect("run");
        stop.store(true, std::sync::atomic::Ordering::Relaxed);
        if let Some(s) = spinner {
            s.join().expect("spinner");
        }
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let stats: serde_json::Value =
            serde_json::from_slice(&std::fs::read(d.join(format!("{out}.json"))).expect("stats")).expect("json");
        // The pilots' figures less their measured seconds: what the choice was made from.
        let mut pilots = stats["auto"]["pilots"].clone();
        for p in pilots.as_array_mut().expect("pilots") {
            p.as_object_mut().expect("pilot").remove("seconds_per_image");
        }
        (stats["strategy"].clone(), stats["sampler"].clone(), pilots, common::exr_image(&d.join(format!("{out}.exr"))))
    };
    let spp = ["--spp", "128"];
    let one = run("1", &spp, "one", false);
    let two = run("2", &spp, "two", true);
    let three = run("3", &spp, "three", false);
    assert!(one.2.as_array().is_some_and(|p| p.len() >= 3), "{:?}", one.2);
    for other in [&two, &three] {
        assert_eq!((&one.0, &one.1, &one.2), (&other.0, &other.1, &other.2), "the choice differs");
        assert!(one.3 == other.3, "the image differs");
    }
    let time = ["--time", "0.3"];
    let (a, b) = (run("1", &time, "t1", true), run("2", &time, "t2", false));
    assert_eq!((&a.0, &a.1, &a.2), (&b.0, &b.1, &b.2), "under --time the choice differs");
}

#[test]
fn cli_names_the_choice_and_refuses_splits_and_resumes() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let [scene, map] = small_sun(d, 1);
    let base = ["render", &scene, "--env", &map, "--width", "32", "--height", "32", "--threads", "2"];
    let run = |extra: &[&str]| Command::new(common::bin()).args(base).args(extra).current_dir(d).output().expect("run");
    let o = run(&["--spp", "256", "--strategy", "auto", "--sampler", "auto", "-o", "a.exr", "--stats", "a.json"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("auto chose") && err.contains("(auto: "), "{err}");
    let stats: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("a.json")).expect("stats")).expect("json");
    assert_eq!(stats["auto"]["strategy"], stats["strategy"]);
    assert_eq!(stats["auto"]["sampler"], stats["sampler"]);
    assert_ne!(stats["strategy"], "bsdf");
    let pilots = stats["auto"]["pilots"].as_array().map_or(0, Vec::len);
    assert!(pilots == 3 || pilots == 6, "{pilots} pilots");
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

/// Pilots of `--light-samples auto` alone (the strategy and sampler fixed: mis, sobol) for a
/// `size`² image of `files` at `budget`.
fn choose_light_samples(files: &[String; 2], budget: Budget, size: u32) -> Choice {
    let render = RenderOptions {
        method: MethodOptions { light_samples: Pick::Auto, ..Default::default() },
        ..Default::default()
    };
    let env = EnvironmentOptions { env: Some(files[1].clone().into()), ..Default::default() };
    let job =
        RenderJob::load(Path::new(&files[0]), &ImageOptions::new(size, size), &env, &render, budget).expect("job");
    assert!(job.auto.light_samples && !job.auto.strategy && !job.auto.sampler);
    let acc = job.accel().expect("accel");
    let c = auto::choose(&job, acc.as_ref(), &job.settings, job.auto, budget).expect("pilots");
    for p in &c.pilots {
        eprintln!(
            "  {}:{} relMSE {:.3e} cost {:.3e} score {:.3e}",
            p.strategy, p.light_samples, p.rel_mse, p.cost, p.score
        );
    }
    eprintln!("  {}", c.describe());
    c
}

/// More light samples at the first hit pay where that hit's direct light from a broad map is
/// the error (a lone diffuse sphere under a sky with a wide bright window), and not where one
/// sample already finds the light (a diffuse plane under a small sun): the pilots must see both.
#[test]
fn light_samples_auto_takes_more_only_where_the_first_hits_direct_light_is_the_error() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let scene = d.join("sphere.glb");
    let spec = SceneSpec {
        meshes: vec![embrace::scene::procedural::uv_sphere(Vec3::ZERO, 1.0, 32, 64, true, 0)],
        materials: vec![MaterialData::phong("diffuse", [0.8; 3], [0.0; 3], 0.0)],
        camera: Some((Vec3::new(0.0, 0.0, 4.0), Vec3::ZERO, 40.0)),
        environment: None,
    };
    write_glb(&spec, &scene).expect("scene");
    // A blue sky with a light of radiance `l` within angle acos(`cos`) of one direction, as a map.
    let light = Vec3::new(0.6, 0.5, 0.62).normalize();
    let map = |name: &str, cos: f32, l: Vec3| {
        let sky = move |d: Vec3| {
            let blue = Vec3::new(0.3, 0.45, 0.8) * (0.2 + d.y.max(0.0)) + Vec3::splat(0.05);
            if d.dot(light) > cos {
                blue + l
            } else {
                blue
            }
        };
        let hdr = d.join(name);
        write_latlong_hdr(&hdr, 128, 64, sky).expect("map");
        [scene.to_string_lossy().into_owned(), hdr.to_string_lossy().into_owned()]
    };
    let broad = map("window.hdr", 0.8, Vec3::new(6.0, 5.5, 5.0));
    let c = choose_light_samples(&broad, Budget::Spp(256), 96);
    assert!(c.skipped.is_none() && c.light_samples > 1, "broad map: {}", c.describe());
    // Candidates 1, 2 and 4 of the one method, and the choice is the best by the margin.
    let counts: Vec<u32> = c.pilots.iter().map(|p| p.light_samples).collect();
    assert_eq!(counts, [1, 2, 4]);
    assert!(c.pilots.iter().all(|p| (p.strategy, p.sampler) == (Strategy::Mis, SamplerKind::Sobol)));
    let chosen = c.pilots.iter().find(|p| p.light_samples == c.light_samples).expect("chosen pilot");
    assert!(chosen.score * auto::LIGHT_MARGIN < c.pilots[0].score);
    assert!(c.pilots[1].rays.extra_light > 0 && c.pilots[2].rays.extra_light > c.pilots[1].rays.extra_light);

    // The same sky with a sun of about two texels that holds most of the light instead of the
    // window: its light samples are placed inside the sun's texels, and a second one adds little.
    let sun = map("sun.hdr", 0.9992, Vec3::new(3000.0, 2800.0, 2500.0));
    let c = choose_light_samples(&sun, Budget::Spp(256), 96);
    assert!(c.skipped.is_none() && c.light_samples == 1, "small sun: {}", c.describe());
}

/// A glossy Phong sphere (ρd `kd`, ρs `ks`, exponent `n`) seen from +z under a dim sky with
/// bright discs of radiance `l` within angle acos(`cos`) of `lights`, as a 128×64 map.
fn glossy_sphere(dir: &Path, (kd, ks, n): (f32, f32, f32), lights: &[Vec3], cos: f32, l: f32) -> [String; 2] {
    let scene = dir.join(format!("sphere_{ks}.glb"));
    let spec = SceneSpec {
        meshes: vec![embrace::scene::procedural::uv_sphere(Vec3::ZERO, 1.0, 32, 64, true, 0)],
        materials: vec![MaterialData::phong("glossy", [kd; 3], [ks; 3], n)],
        camera: Some((Vec3::new(0.0, 0.0, 4.0), Vec3::ZERO, 40.0)),
        environment: None,
    };
    write_glb(&spec, &scene).expect("scene");
    let lights: Vec<Vec3> = lights.iter().map(|d| d.normalize()).collect();
    let sky = move |d: Vec3| {
        let base = Vec3::new(0.1, 0.15, 0.3) * (0.3 + d.y.max(0.0));
        if lights.iter().any(|c| d.dot(*c) > cos) {
            base + Vec3::splat(l)
        } else {
            base
        }
    };
    let hdr = dir.join(format!("lights_{n}.hdr"));
    write_latlong_hdr(&hdr, 128, 64, sky).expect("map");
    [scene.to_string_lossy().into_owned(), hdr.to_string_lossy().into_owned()]
}

/// The job of `--strategy auto` alone (sobol fixed) for a `size`² image of `files` (under the
/// uniform sky where `files[1]` is empty) at `budget`.
fn strategy_job(files: &[String; 2], budget: Budget, size: u32) -> RenderJob {
    let render =
        RenderOptions { method: MethodOptions { strategy: Pick::Auto, ..Default::default() }, ..Default::default() };
    let map = (!files[1].is_empty()).then(|| files[1].clone().into());
    let env = EnvironmentOptions { uniform: map.is_none(), env: map, ..Default::default() };
    let job =
        RenderJob::load(Path::new(&files[0]), &ImageOptions::new(size, size), &env, &render, budget).expect("job");
    assert!(job.auto.strategy && !job.auto.sampler && !job.auto.light_samples);
    job
}

/// The pilots of [`strategy_job`].
fn choose_strategy(files: &[String; 2], budget: Budget, size: u32) -> Choice {
    let job = strategy_job(files, budget, size);
    let acc = job.accel().expect("accel");
    let c = auto::choose(&job, acc.as_ref(), &job.settings, job.auto, budget).expect("pilots");
    for p in &c.pilots {
        eprintln!(
            "  {:<8} cost {:.3e}  relMSE {:.3e}  mean {:.4}  guard z {:>6}  score {:.3e}{}",
            p.strategy.name(),
            p.cost,
            p.rel_mse,
            p.mean,
            p.guard_z.map(|z| format!("{z:.1}")).unwrap_or_default(),
            p.score,
            p.disqualified.as_ref().map(|d| format!("  OUT: {d}")).unwrap_or_default()
        );
    }
    eprintln!("  {}", c.describe());
    c
}

/// `product` is a strategy candidate exactly where it can gain ([`auto::product_is_candidate`]):
/// a glossy sphere (n = 200) under a map with two small bright discs, not the same sphere
/// diffuse under that map nor the glossy one under the uniform sky (whose pilots are the three
/// strategies' as before). Where it is one, its pilot is rendered after the others, guarded,
/// scored and named in the stats, and dropped where the budget pays for three pilots but not
/// four. Its pilot error per image is about half mis's here (0.47× at this size), but its image
/// costs 2.7× mis's, so mis wins: the choice is the lowest score.
#[test]
fn product_is_a_strategy_candidate_only_for_a_glossy_lobe_under_a_map() {
    let dir = tempfile::tempdir().expect("tempdir");
    let lights = [Vec3::new(0.6, 0.5, 0.62), Vec3::new(-0.7, 0.3, 0.2)];
    let glossy = glossy_sphere(dir.path(), (0.0, 0.9, 200.0), &lights, 0.995, 100.0);
    let budget = Budget::Spp(1024);
    assert!(auto::product_is_candidate(&strategy_job(&glossy, budget, 64)));
    let uniform = [glossy[0].clone(), String::new()];
    assert!(!auto::product_is_candidate(&strategy_job(&uniform, budget, 64)), "glossy under the uniform sky");
    let diffuse = glossy_sphere(dir.path(), (0.8, 0.0, 200.0), &lights, 0.995, 100.0);
    assert!(!auto::product_is_candidate(&strategy_job(&diffuse, budget, 64)), "diffuse under the map");
    let c = choose_strategy(&diffuse, Budget::Spp(48), 64);
    assert_eq!(c.pilots.iter().map(|p| p.strategy).collect::<Vec<_>>(), [Strategy::Mis, Strategy::Bsdf, Strategy::Env]);

    let c = choose_strategy(&glossy, budget, 64);
    let names: Vec<_> =
        c.json(None)["pilots"].as_array().expect("pilots").iter().map(|p| p["strategy"].clone()).collect();
    assert_eq!(names, ["mis", "bsdf", "env", "product"], "the stats' pilots");
    let (mis, product) = (&c.pilots[0], &c.pilots[3]);
    assert!(product.disqualified.is_none() && product.guard_z.is_some(), "{product:?}");
    assert!(product.rel_mse < 0.75 * mis.rel_mse, "product's pilot lost its gain per sample: {product:?}");
    assert!(product.cost > 2.0 * mis.cost, "product's pilot priced as mis's: {product:?}");
    let best = c.pilots.iter().filter(|p| p.disqualified.is_none()).min_by(|a, b| a.score.total_cmp(&b.score));
    assert_eq!(Some(c.strategy), best.map(|p| p.strategy), "auto chose another than the best score");
    // At 48 spp the three strategies' smallest pilots fit in the pilots' share, product's too not.
    let small = choose_strategy(&glossy, Budget::Spp(48), 64);
    assert!(small.skipped.is_none(), "{}", small.describe());
    assert!(small.pilots.iter().all(|p| p.strategy != Strategy::Product), "{}", small.describe());
}
