//! `embrace bench`: raw ray rates of each compiled backend (camera, incoherent bounce and shadow
//! rays; 1 and 2 threads), BVH build time, and scene memory per triangle — measured side by side
//! in one process so that ratios between backends are trustworthy on a noisy machine.

use std::time::Instant;

use glam::Vec3;
use rayon::prelude::*;
use serde_json::{json, Value};

use crate::accel::{self, Accel, Ray};
use crate::error::{Error, Result};
use crate::scene::Scene;

/// The ray sets every backend traces: identical for all of them.
pub struct RaySets {
    /// Primary rays on a regular pixel grid.
    pub camera: Vec<Ray>,
    /// Rays leaving camera-ray hit points in cosine-distributed directions.
    pub bounce: Vec<Ray>,
    /// Segments from hit points towards fixed distant directions (occlusion queries).
    pub shadow: Vec<Ray>,
}

/// Builds the ray sets with a reference backend: a `side`×`side` camera grid, then one bounce
/// and one shadow ray per camera hit.
pub fn ray_sets(scene: &Scene, reference: &dyn Accel, side: u32) -> Result<RaySets> {
    let cam = scene.camera(None, 1.0)?;
    let eps = 5e-5 * scene.bounding_sphere().1;
    let mut camera = Vec::with_capacity((side * side) as usize);
    for y in 0..side {
        for x in 0..side {
            camera.push(Ray::new(cam.position, cam.direction(x as f32 + 0.5, y as f32 + 0.5, side, side)));
        }
    }
    let mut bounce = Vec::new();
    let mut shadow = Vec::new();
    let mut h = 0x2545_F491_4F6C_DD1Du64;
    let mut rnd = || {
        h ^= h << 13;
        h ^= h >> 7;
        h ^= h << 17;
        (h >> 40) as f32 / (1u64 << 24) as f32
    };
    let sun = Vec3::new(0.3, 0.8, 0.5).normalize();
    for r in &camera {
        if let Some(hit) = reference.intersect(r) {
            let n = if hit.ng.dot(r.dir) > 0.0 { -hit.ng } else { hit.ng };
            let p = r.org + r.dir * hit.t + n * eps;
            let f = crate::sampling::Frame::from_z(n);
            let (u1, u2) = (rnd(), rnd());
            let (s, phi) = ((1.0 - u2).max(0.0).sqrt(), 2.0 * std::f32::consts::PI * u1);
            bounce.push(Ray::new(p, f.to_world(Vec3::new(s * phi.cos(), s * phi.sin(), u2.sqrt()))));
            let l = if sun.dot(n) > 0.0 { sun } else { -sun };
            shadow.push(Ray::new(p, l));
        }
    }
    if bounce.is_empty() {
        return Err(Error::file(&scene.path, "no camera ray hits the scene; nothing to benchmark"));
    }
    Ok(RaySets { camera, bounce, shadow })
}

fn rate(accel: &dyn Accel, rays: &[Ray], threads: usize, occlusion: bool, repeats: usize) -> Result<f64> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Error::internal(format!("thread pool: {e}")))?;
    let chunk = 4096;
    let t = Instant::now();
    let hits: usize = pool.install(|| {
        (0..repeats)
            .map(|_| {
                rays.par_chunks(chunk)
                    .map(|c| {
                        accel.prepare_thread();
                        if occlusion {
                            c.iter().filter(|r| accel.occluded(r)).count()
                        } else {
                            c.iter().filter(|r| accel.intersect(r).is_some()).count()
                        }
                    })
                    .sum::<usize>()
            })
            .sum()
    });
    std::hint::black_box(hits);
    Ok((rays.len() * repeats) as f64 / t.elapsed().as_secs_f64())
}

/// Runs the benchmark and returns its JSON report (also printed as a table unless `json`).
pub fn run(scene: &Scene, side: u32, repeats: usize, json_out: bool) -> Result<Value> {
    let mut results = Vec::new();
    let mut sets = None;
    for &name in accel::COMPILED {
        let t = Instant::now();
        let accel = accel::build(scene, Some(name))?;
        let build_s = t.elapsed().as_secs_f64();
        if sets.is_none() {
            sets = Some(ray_sets(scene, accel.as_ref(), side)?);
        }
        let s = sets.as_ref().ok_or_else(|| Error::internal("ray sets"))?;
        for threads in [1usize, 2] {
            let cam = rate(accel.as_ref(), &s.camera, threads, false, repeats)?;
            let bnc = rate(accel.as_ref(), &s.bounce, threads, false, repeats)?;
            let shd = rate(accel.as_ref(), &s.shadow, threads, true, repeats)?;
            results.push(json!({"backend": name, "threads": threads, "build_seconds": build_s,
                "camera_mrays": cam / 1e6, "bounce_mrays": bnc / 1e6, "shadow_mrays": shd / 1e6,
                "accel_bytes": accel.memory_bytes()}));
        }
    }
    let tris = scene.triangle_count();
    let report = json!({
        "scene": scene.path.display().to_string(),
        "triangles": tris,
        "scene_bytes": scene.memory_bytes(),
        "scene_bytes_per_triangle": scene.memory_bytes() as f64 / tris.max(1) as f64,
        "rays": sets.as_ref().map(|s| json!({"camera": s.camera.len(), "bounce": s.bounce.len(), "shadow": s.shadow.len()})),
        "results": results,
    });
    if !json_out {
        println!(
            "{} — {} triangles, scene memory {:.1} bytes/triangle",
            scene.path.display(),
            tris,
            scene.memory_bytes() as f64 / tris.max(1) as f64
        );
        println!(
            "{:<8} {:>7} {:>9} {:>12} {:>12} {:>12} {:>12}",
            "backend", "threads", "build s", "camera Mr/s", "bounce Mr/s", "shadow Mr/s", "accel MiB"
        );
        for r in report["results"].as_array().into_iter().flatten() {
            println!(
                "{:<8} {:>7} {:>9.3} {:>12.2} {:>12.2} {:>12.2} {:>12.1}",
                r["backend"].as_str().unwrap_or("?"),
                r["threads"],
                r["build_seconds"].as_f64().unwrap_or(0.0),
                r["camera_mrays"].as_f64().unwrap_or(0.0),
                r["bounce_mrays"].as_f64().unwrap_or(0.0),
                r["shadow_mrays"].as_f64().unwrap_or(0.0),
                r["accel_bytes"].as_f64().unwrap_or(0.0) / (1024.0 * 1024.0),
            );
        }
    } else {
        println!("{}", serde_json::to_string_pretty(&report).map_err(Error::internal)?);
    }
    Ok(report)
}
