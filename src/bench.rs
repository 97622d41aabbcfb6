//! `embrace bench`: raw ray rates of each compiled backend (camera rays singly and in packets,
//! incoherent bounce rays, shadow rays; 1 and 2 threads), the full integrator's rates on the same
//! mesh, BVH build time, scene memory per triangle and peak resident memory — all measured side by
//! side in one process, so ratios between backends and against the raw rate are trustworthy on a
//! noisy machine.

use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::Vec3;
use rayon::prelude::*;
use serde_json::{json, Value};

use crate::accel::{self, Accel, Backend, Hit, Ray, PACKET};
use crate::error::{Error, Result};
use crate::integrator::{Budget, Rendered, Settings, BATCH, BYTES_PER_PATH, DEFAULT_MAX_DEPTH};
use crate::job::{EnvironmentOptions, ImageOptions, MethodOptions, RenderJob, RenderOptions};
use crate::sampling::xorshift::XorShift64;
use crate::scene::procedural::{sphere_cloud, write_glb, MaterialData, SceneSpec};
use crate::scene::Scene;

/// The ray sets every backend traces: identical for all of them.
pub struct RaySets {
    /// Primary rays, in 4×4 pixel blocks so that each run of 16 is a coherent packet.
    pub camera: Vec<Ray>,
    /// Rays leaving camera-ray hit points in cosine-distributed directions.
    pub bounce: Vec<Ray>,
    /// Segments from hit points towards a fixed direction (occlusion queries).
    pub shadow: Vec<Ray>,
}

/// Builds the ray sets with a reference backend: a `side`×`side` camera grid (side rounded up to a
/// multiple of 4), then one bounce and one shadow ray per camera hit.
pub fn ray_sets(scene: &Scene, reference: &dyn Accel, side: u32) -> Result<RaySets> {
    let side = side.div_ceil(4) * 4;
    let cam = scene.camera(None, 1.0)?;
    let eps = scene.ray_offset();
    let mut camera = Vec::with_capacity((side * side) as usize);
    for by in (0..side).step_by(4) {
        for bx in (0..side).step_by(4) {
            for y in by..by + 4 {
                for x in bx..bx + 4 {
                    camera.push(Ray::new(cam.position, cam.direction(x as f32 + 0.5, y as f32 + 0.5, side, side)));
                }
            }
        }
    }
    let mut bounce = Vec::new();
    let mut shadow = Vec::new();
    let mut rng = XorShift64::new(0x2545_F491_4F6C_DD1D);
    let mut rnd = || rng.next_f32();
    let sun = Vec3::new(0.3, 0.8, 0.5).normalize();
    for r in &camera {
        if let Some(hit) = reference.intersect(r) {
            let n = if hit.ng.dot(r.dir) > 0.0 { -hit.ng } else { hit.ng };
            let p = r.org + r.dir * hit.t + n * eps;
            let f = crate::sampling::Frame::from_z(n);
            let u = glam::Vec2::new(rnd(), rnd());
            bounce.push(Ray::new(p, f.to_world(crate::sampling::warp::square_to_cosine_hemisphere(u))));
            let l = if sun.dot(n) > 0.0 { sun } else { -sun };
            shadow.push(Ray::new(p, l));
        }
    }
    if bounce.is_empty() {
        return Err(Error::file(&scene.path, "no camera ray hits the scene; nothing to benchmark"));
    }
    Ok(RaySets { camera, bounce, shadow })
}

#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Closest,
    Packet,
    Occlusion,
}

fn pool(threads: usize) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Error::internal(format!("thread pool: {e}")))
}

/// The thread counts measured.
const THREADS: [usize; 2] = [1, 2];

/// Rays per second for each of [`THREADS`]: the fastest of `repeats` timed passes (after one
/// untimed warm-up pass each), the thread counts taking turns pass by pass so that a slow spell
/// of a shared machine hits both alike. Each pass traces `rays` over and over until at least
/// [`PASS_RAYS`] rays, in chunks spread over the workers: long enough to dwarf thread wake-up.
fn rates(accel: &dyn Accel, rays: &[Ray], kind: Kind, repeats: usize) -> Result<[f64; 2]> {
    let chunk = 1024;
    let laps = PASS_RAYS.div_ceil(rays.len().max(1));
    let pools = [pool(THREADS[0])?, pool(THREADS[1])?];
    let chunks: Vec<&[Ray]> = rays.chunks(chunk).collect();
    let pass = || {
        (0..laps * chunks.len())
            .into_par_iter()
            .map(|k| chunks[k % chunks.len()])
            .map(|c| {
                accel.prepare_thread();
                match kind {
                    Kind::Closest => c.iter().filter(|r| accel.intersect(r).is_some()).count(),
                    Kind::Occlusion => c.iter().filter(|r| accel.occluded(r)).count(),
                    Kind::Packet => {
                        let mut out = [None::<Hit>; PACKET];
                        c.chunks(PACKET)
                            .map(|p| {
                                accel.intersect_packet(p, &mut out[..p.len()]);
                                out[..p.len()].iter().filter(|h| h.is_some()).count()
                            })
                            .sum()
                    }
                }
            })
            .sum::<usize>()
    };
    for p in &pools {
        std::hint::black_box(p.install(pass));
    }
    let mut best = [f64::INFINITY; 2];
    for _ in 0..repeats {
        for (b, p) in best.iter_mut().zip(&pools) {
            let t = Instant::now();
            std::hint::black_box(p.install(pass));
            *b = b.min(t.elapsed().as_secs_f64());
        }
    }
    Ok(best.map(|b| (laps * rays.len()) as f64 / b))
}

/// The fewest rays one timed pass of [`rates`] traces.
const PASS_RAYS: usize = 1 << 19;

/// Peak resident memory of this process in bytes (Linux `VmHWM`), if known.
pub fn peak_rss() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// A procedural mesh of about `triangles` triangles: overlapping spheres, for depth complexity,
/// seen by a camera close enough that the cloud fills the frame (nearly every camera ray hits, so
/// the benchmark measures traversal and shading rather than sky lookups).
pub fn procedural_scene(dir: &Path, triangles: usize) -> Result<PathBuf> {
    let per_sphere = 9_800; // 50 rings × 100 segments × 2 − 2·100 pole triangles
    let count = triangles.div_ceil(per_sphere).max(1) as u32;
    let spec = SceneSpec {
        meshes: vec![sphere_cloud(count, 50, 100, 0)],
        materials: vec![MaterialData::phong("grey", [0.6; 3], [0.2; 3], 50.0)],
        camera: Some((Vec3::new(0.0, 0.0, 2.2), Vec3::ZERO, 40.0)),
        ..Default::default()
    };
    let path = dir.join(format!("embrace-bench-{count}spheres.glb"));
    write_glb(&spec, &path)?;
    Ok(path)
}

/// The default scenes: the procedural mesh (written to `dir`), plus
/// `../shared/assets/models/lucy_100k.glb` when present (a note on stderr says when it is absent).
pub fn default_scenes(dir: &Path, triangles: usize) -> Result<Vec<PathBuf>> {
    let mut scenes = vec![procedural_scene(dir, triangles)?];
    let lucy = PathBuf::from("../shared/assets/models/lucy_100k.glb");
    if lucy.exists() {
        scenes.push(lucy);
    } else {
        eprintln!("embrace: note: {} is absent; measuring the procedural mesh only", lucy.display());
    }
    Ok(scenes)
}

/// The default map of the integrator runs, `../shared/assets/hdri/quarry_01_1k.hdr`, when present
/// (else None: a uniform sky).
pub fn default_env() -> Option<PathBuf> {
    let p = PathBuf::from("../shared/assets/hdri/quarry_01_1k.hdr");
    p.exists().then_some(p)
}

/// What `embrace bench` measures.
pub struct BenchConfig {
    /// Scenes to measure.
    pub scenes: Vec<PathBuf>,
    /// The integrator runs' environment (the uniform sky with `uniform`).
    pub environment: EnvironmentOptions,
    /// The integrator's strategy and sampler (the setting: mis, sobol).
    pub method: MethodOptions,
    /// Camera grid side for the raw rays.
    pub side: u32,
    /// Passes over each ray set.
    pub repeats: usize,
    /// Integrator image side and spp.
    pub image: u32,
    /// Integrator samples per pixel.
    pub spp: u32,
}

impl BenchConfig {
    /// `embrace bench`'s defaults (the setting) for `scenes` under the lat-long map `env`
    /// (the uniform sky when None): `mis`, `sobol`, camera rays on a 512² grid, 5 passes, the
    /// integrator at 256² and 4 spp.
    pub fn new(scenes: Vec<PathBuf>, env: Option<PathBuf>) -> Self {
        BenchConfig {
            scenes,
            environment: EnvironmentOptions { uniform: env.is_none(), env, ..Default::default() },
            method: MethodOptions::default(),
            side: 512,
            repeats: 5,
            image: 256,
            spp: 4,
        }
    }
}

/// Runs the benchmark over every scene and compiled backend; returns the JSON report.
pub fn run(cfg: &BenchConfig) -> Result<Value> {
    if cfg.method.strategy.is_auto() || cfg.method.sampler.is_auto() || cfg.method.light_samples.is_auto() {
        return Err(Error::input(
            "bench measures one method: name a --strategy, a --sampler and --light-samples (auto is for render and compare)",
        ));
    }
    let mut scenes = Vec::new();
    let mut env_file = None;
    for path in &cfg.scenes {
        let t = Instant::now();
        let render = RenderOptions { method: cfg.method.clone(), ..Default::default() };
        let image = ImageOptions::new(cfg.image, cfg.image);
        let job = RenderJob::load(path, &image, &cfg.environment, &render, Budget::Spp(cfg.spp))?;
        let load_s = t.elapsed().as_secs_f64();
        env_file = job.environment_file.clone();
        let mut sets = None;
        let mut backends = Vec::new();
        for &backend in accel::COMPILED {
            let (accel, build_s) = fastest_build(&job, backend, cfg.repeats.min(3))?;
            if sets.is_none() {
                sets = Some(ray_sets(&job.scene, accel.as_ref(), cfg.side)?);
            }
            let s = sets.as_ref().ok_or_else(|| Error::internal("ray sets"))?;
            let runs = measure_backend(&job, accel.as_ref(), s, cfg)?;
            backends
                .push(json!({"backend": backend.name(), "build_seconds": build_s, "accel_bytes": accel.memory_bytes(),
                "runs": runs}));
        }
        let scene = &job.scene;
        let tris = scene.triangle_count();
        scenes.push(json!({
            "scene": path.display().to_string(),
            "triangles": tris,
            "load_seconds": load_s,
            "scene_bytes": scene.memory_bytes(),
            "scene_bytes_per_triangle": scene.memory_bytes() as f64 / tris.max(1) as f64,
            "rays": sets.as_ref().map(|s| json!({"camera": s.camera.len(), "bounce": s.bounce.len(), "shadow": s.shadow.len()})),
            "backends": backends,
        }));
    }
    Ok(json!({"scenes": scenes, "peak_rss_bytes": peak_rss(), "image": cfg.image, "spp": cfg.spp,
        "strategy": cfg.method.strategy.to_string(), "sampler": cfg.method.sampler.to_string(), "max_depth": DEFAULT_MAX_DEPTH,
        "env": env_file.map(|p| p.display().to_string()),
        "batch_paths": BATCH, "batch_bytes_per_path": BYTES_PER_PATH}))
}

/// The fastest of `tries` builds of `backend` over the job's scene (each earlier BVH is dropped
/// first), as for the ray rates.
fn fastest_build(job: &RenderJob, backend: Backend, tries: usize) -> Result<(Box<dyn Accel + '_>, f64)> {
    let mut build_s = f64::INFINITY;
    let mut accel = None;
    for _ in 0..tries.max(1) {
        drop(accel.take());
        let t = Instant::now();
        accel = Some(accel::build(&job.scene, backend)?);
        build_s = build_s.min(t.elapsed().as_secs_f64());
    }
    Ok((accel.ok_or_else(|| Error::internal("no build"))?, build_s))
}

/// One backend's raw rates and integrator runs, per thread count of [`THREADS`].
fn measure_backend(job: &RenderJob, acc: &dyn Accel, s: &RaySets, cfg: &BenchConfig) -> Result<Vec<Value>> {
    let camera = rates(acc, &s.camera, Kind::Closest, cfg.repeats)?;
    let packet = rates(acc, &s.camera, Kind::Packet, cfg.repeats)?;
    let bounce = rates(acc, &s.bounce, Kind::Closest, cfg.repeats)?;
    let shadow = rates(acc, &s.shadow, Kind::Occlusion, cfg.repeats)?;
    let integrators = THREADS
        .iter()
        .map(|&threads| job.integrator(acc, Settings { threads, ..job.settings.clone() }))
        .collect::<Result<Vec<_>>>()?;
    // The fastest of a few identical renders (same rays, same image) per thread count,
    // the thread counts taking turns, as for the raw rates.
    let mut best: Vec<Option<Rendered>> = vec![None; THREADS.len()];
    for _ in 0..cfg.repeats {
        for (b, integrator) in best.iter_mut().zip(&integrators) {
            let out = integrator.render(&|_, _| {})?;
            if b.as_ref().is_none_or(|b| out.seconds < b.seconds) {
                *b = Some(out);
            }
        }
    }
    let mut runs = Vec::new();
    for (i, out) in best.into_iter().enumerate() {
        let out = out.ok_or_else(|| Error::internal("no render"))?;
        let r = out.rays;
        // The time the same rays would take at the raw rates, over the time they took.
        let raw_s =
            r.camera as f64 / packet[i].max(camera[i]) + r.bounce as f64 / bounce[i] + r.shadow as f64 / shadow[i];
        let paths = (cfg.image * cfg.image * cfg.spp) as f64;
        runs.push(json!({
            "threads": THREADS[i],
            "camera_mrays": camera[i] / 1e6,
            "camera_packet_mrays": packet[i] / 1e6,
            "bounce_mrays": bounce[i] / 1e6,
            "shadow_mrays": shadow[i] / 1e6,
            "integrator_mpaths": paths / out.seconds / 1e6,
            "integrator_mrays": r.total() as f64 / out.seconds / 1e6,
            "integrator_fraction_of_raw": raw_s / out.seconds,
        }));
    }
    Ok(runs)
}

/// The report as a table.
pub fn table(report: &Value) -> String {
    let f = |v: &Value| v.as_f64().unwrap_or(f64::NAN);
    let mut out = format!(
        "integrator: {}/{}, depth {}, {}x{} at {} spp, under {}\n",
        report["strategy"].as_str().unwrap_or("?"),
        report["sampler"].as_str().unwrap_or("?"),
        report["max_depth"],
        report["image"],
        report["image"],
        report["spp"],
        report["env"].as_str().unwrap_or("the uniform sky")
    );
    for s in report["scenes"].as_array().into_iter().flatten() {
        out += &format!(
            "{} — {} triangles, scene memory {:.1} bytes/triangle\n",
            s["scene"].as_str().unwrap_or("?"),
            s["triangles"],
            f(&s["scene_bytes_per_triangle"])
        );
        out += &format!(
            "{:<7} {:>3} {:>8} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>8} {:>9}\n",
            "backend",
            "thr",
            "build s",
            "cam Mr/s",
            "pkt Mr/s",
            "bnc Mr/s",
            "shd Mr/s",
            "int Mr/s",
            "int Mp/s",
            "int/raw",
            "accel MiB"
        );
        for b in s["backends"].as_array().into_iter().flatten() {
            for r in b["runs"].as_array().into_iter().flatten() {
                out += &format!(
                    "{:<7} {:>3} {:>8.3} {:>9.2} {:>9.2} {:>9.2} {:>9.2} {:>9.2} {:>9.3} {:>7.0}% {:>9.1}\n",
                    b["backend"].as_str().unwrap_or("?"),
                    r["threads"],
                    f(&b["build_seconds"]),
                    f(&r["camera_mrays"]),
                    f(&r["camera_packet_mrays"]),
                    f(&r["bounce_mrays"]),
                    f(&r["shadow_mrays"]),
                    f(&r["integrator_mrays"]),
                    f(&r["integrator_mpaths"]),
                    100.0 * f(&r["integrator_fraction_of_raw"]),
                    f(&b["accel_bytes"]) / (1024.0 * 1024.0)
                );
            }
        }
        out += &ratios(s);
    }
    if let (Some(n), Some(b)) = (report["batch_paths"].as_u64(), report["batch_bytes_per_path"].as_u64()) {
        out +=
            &format!("batch state: {b} bytes per path in flight, {n} paths a batch ({} KiB a thread)\n", n * b / 1024);
    }
    if let Some(p) = report["peak_rss_bytes"].as_f64() {
        out += &format!("peak resident memory {:.0} MiB\n", p / (1024.0 * 1024.0));
    }
    out
}

/// The ratios the performance targets are stated in, for one scene of the report: 2 threads over
/// 1 per backend and ray kind, and every other backend over the first (obvhs over embree).
fn ratios(scene: &Value) -> String {
    const KINDS: [(&str, &str); 4] = [
        ("camera_mrays", "camera"),
        ("bounce_mrays", "bounce"),
        ("shadow_mrays", "shadow"),
        ("integrator_mrays", "integrator"),
    ];
    let rate = |b: &Value, threads: u64, key: &str| {
        b["runs"].as_array().into_iter().flatten().find(|r| r["threads"] == threads).and_then(|r| r[key].as_f64())
    };
    let fmt = |pairs: Vec<(&str, Option<f64>)>| {
        pairs
            .into_iter()
            .map(|(k, v)| format!("{k} {}", v.map_or("-".into(), |v| format!("{v:.2}"))))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let backends: Vec<&Value> = scene["backends"].as_array().into_iter().flatten().collect();
    let mut out = String::new();
    for b in &backends {
        let pairs =
            KINDS.iter().map(|&(key, name)| (name, rate(b, 2, key).zip(rate(b, 1, key)).map(|(a, c)| a / c))).collect();
        out += &format!("  {} 2 threads / 1: {}\n", b["backend"].as_str().unwrap_or("?"), fmt(pairs));
    }
    if let Some((first, rest)) = backends.split_first() {
        for b in rest {
            for threads in [1, 2] {
                let pairs = KINDS[..3]
                    .iter()
                    .map(|&(key, name)| {
                        (name, rate(b, threads, key).zip(rate(first, threads, key)).map(|(a, c)| a / c))
                    })
                    .collect();
                out += &format!(
                    "  {} / {} at {threads} thread(s): {}\n",
                    b["backend"].as_str().unwrap_or("?"),
                    first["backend"].as_str().unwrap_or("?"),
                    fmt(pairs)
                );
            }
        }
    }
    out
}
