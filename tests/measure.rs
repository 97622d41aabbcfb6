//! Measurements for the closing notes, not tests: `cargo test --release --test measure -- --ignored --nocapture`.
//! They print figures and assert nothing beyond sanity; speed is never asserted in a unit test.

mod common;

use std::time::Instant;

use embrace::accel::{self, Backend};
use embrace::env::{Environment, Mapping};
use embrace::integrator::{Integrator, Settings, Strategy};
use embrace::sampling::SamplerKind;
use embrace::scene::procedural::{ground, uv_sphere, write_glb, MaterialData, SceneSpec};
use embrace::scene::Scene;
use glam::{Vec2, Vec3};

fn settings(scene: &Scene, size: u32, spp: u32, strategy: Strategy, seed: u64) -> Settings {
    let camera = scene.camera(None, 1.0).expect("camera");
    Settings { strategy, seed, threads: 2, ..Settings::new(camera, size, size, spp) }
}

/// Relative MSE: mean over pixels of (x − ref)² / (ref² + 1e-3), on luminance.
fn rel_mse(img: &[embrace::Rgb], reference: &[embrace::Rgb]) -> f64 {
    img.iter()
        .zip(reference)
        .map(|(a, b)| {
            let (a, b) = (embrace::luminance(*a) as f64, embrace::luminance(*b) as f64);
            (a - b).powi(2) / (b * b + 1e-3)
        })
        .sum::<f64>()
        / img.len() as f64
}

#[test]
#[ignore]
fn strategies_relative_mse_on_a_real_hdri() {
    let Some(map) = common::asset("hdri/quarry_01_1k.hdr") else { return };
    let dir = tempfile::tempdir().expect("tempdir");
    let spec = SceneSpec {
        meshes: vec![uv_sphere(Vec3::new(0.0, 0.5, 0.0), 0.5, 48, 96, true, 0), ground(Vec3::ZERO, 3.0, 1)],
        materials: vec![
            MaterialData::phong("glossy", [0.3, 0.25, 0.2], [0.4, 0.4, 0.4], 100.0),
            MaterialData::phong("ground", [0.6, 0.6, 0.6], [0.0; 3], 0.0),
        ],
        camera: Some((Vec3::new(0.0, 1.0, 2.5), Vec3::new(0.0, 0.35, 0.0), 40.0)),
        environment: None,
    };
    let path = dir.path().join("scene.glb");
    write_glb(&spec, &path).expect("write");
    let scene = Scene::load(&path).expect("load");
    let (env, _) = Environment::load(&map, Mapping::LatLong, 1.0, 0.0, false).expect("env");
    let acc = accel::build(&scene, Backend::default()).expect("accel");
    let size = 64;
    let render = |strategy, spp, seed| {
        Integrator::new(&scene, acc.as_ref(), &env, settings(&scene, size, spp, strategy, seed))
            .expect("integrator")
            .render(&|_, _| {})
            .expect("render")
    };
    let reference = render(Strategy::Mis, 4096, 99);
    eprintln!("reference: 4096 spp mis in {:.1} s", reference.seconds);
    let spp = 16;
    eprintln!("strategy  spp  seconds  relMSE(equal spp)  relMSE×time (lower = better at equal time)");
    for strategy in [Strategy::Bsdf, Strategy::Env, Strategy::Mis] {
        let mut e = 0.0;
        let mut t = 0.0;
        let seeds = 4;
        for s in 0..seeds {
            let out = render(strategy, spp, s);
            e += rel_mse(&out.film.pixels, &reference.film.pixels);
            t += out.seconds;
        }
        let (e, t) = (e / seeds as f64, t / seeds as f64);
        eprintln!("{:<8} {spp:>4} {t:>8.3} {e:>18.5} {:>14.6}", strategy.name(), e * t);
    }
}

#[test]
#[ignore]
fn env_sample_nanoseconds() {
    let Some(map) = common::asset("hdri/quarry_01_1k.hdr") else { return };
    let (env, _) = Environment::load(&map, Mapping::LatLong, 1.0, 0.0, false).expect("env");
    let n = 2_000_000u32;
    let t = Instant::now();
    let mut acc = 0f32;
    for i in 0..n {
        let u = Vec2::new((i as f32 + 0.5) / n as f32, ((i as u64 * 2654435761) % n as u64) as f32 / n as f32);
        if let Some(s) = env.sample(u) {
            acc += s.pdf;
        }
    }
    let ns = t.elapsed().as_nanos() as f64 / n as f64;
    eprintln!("env.sample on 1024×512: {ns:.1} ns per sample (checksum {acc:e})");
}

#[test]
#[ignore]
fn phong_sphere_image_variance_by_material() {
    let dir = tempfile::tempdir().expect("tempdir");
    let sky = |d: Vec3| {
        embrace::Rgb::new(0.4 + 0.3 * d.y, 0.5, 0.6)
            + if d.y > 0.9 { embrace::Rgb::splat(10.0) } else { embrace::Rgb::ZERO }
    };
    let (w, h) = (64, 32);
    let mut tex = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let (phi, th) = (
                2.0 * std::f32::consts::PI * (x as f32 + 0.5) / w as f32,
                std::f32::consts::PI * (y as f32 + 0.5) / h as f32,
            );
            tex.push(sky(Vec3::new(phi.sin() * th.sin(), th.cos(), -phi.cos() * th.sin())));
        }
    }
    let env = Environment::from_texels(w, h, tex, Mapping::LatLong, 1.0, 0.0).expect("env");
    for (name, d, s, n) in [
        ("diffuse-only", [0.8; 3], [0.0; 3], 0.0),
        ("specular-only", [0.0; 3], [0.8; 3], 50.0),
        ("mixed", [0.4; 3], [0.4; 3], 50.0),
    ] {
        let spec = SceneSpec {
            meshes: vec![uv_sphere(Vec3::ZERO, 1.0, 48, 96, true, 0)],
            materials: vec![MaterialData::phong(name, d, s, n)],
            ..Default::default()
        };
        let p = dir.path().join(format!("{name}.glb"));
        write_glb(&spec, &p).expect("write");
        let scene = Scene::load(&p).expect("load");
        let acc = accel::build(&scene, Backend::default()).expect("accel");
        for strategy in [Strategy::Bsdf, Strategy::Mis] {
            let mut st = settings(&scene, 32, 64, strategy, 1);
            st.sampler = SamplerKind::Random;
            let out = Integrator::new(&scene, acc.as_ref(), &env, st).expect("i").render(&|_, _| {}).expect("r");
            // Per-sample variance (n × variance of the mean) averaged over the pixels the sphere covers.
            let (mut v, mut k) = (0f64, 0);
            for (px, var) in out.film.pixels.iter().zip(&out.film.variance) {
                if *px != env.radiance(Vec3::Z) && var.x > 0.0 {
                    v += var.x as f64 * 64.0;
                    k += 1;
                }
            }
            eprintln!(
                "{name:<14} {:<5} per-sample variance {:.5} over {k} pixels (64 spp)",
                strategy.name(),
                v / k.max(1) as f64
            );
        }
    }
}
