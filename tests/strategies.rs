//! The three strategies converge to the same image on a scene with shadows and interreflection:
//! a glossy sphere on a diffuse ground under a real HDRI (a generated sky when assets are absent).

mod common;

use embrace::accel::{self, Backend};
use embrace::env::{Environment, Mapping};
use embrace::integrator::{Integrator, Settings, Strategy};
use embrace::sampling::SamplerKind;
use embrace::scene::procedural::{ground, uv_sphere, write_glb, write_latlong_hdr, MaterialData, SceneSpec};
use embrace::scene::Scene;
use glam::Vec3;

#[test]
fn bsdf_env_and_mis_agree_within_noise() {
    let dir = tempfile::tempdir().expect("tempdir");
    let spec = SceneSpec {
        meshes: vec![uv_sphere(Vec3::new(0.0, 0.5, 0.0), 0.5, 32, 64, true, 0), ground(Vec3::ZERO, 2.0, 1)],
        materials: vec![
            MaterialData::phong("glossy", [0.3, 0.25, 0.2], [0.4, 0.4, 0.4], 30.0),
            MaterialData::phong("ground", [0.6, 0.6, 0.6], [0.0; 3], 0.0),
        ],
        camera: Some((Vec3::new(0.0, 1.0, 2.5), Vec3::new(0.0, 0.35, 0.0), 40.0)),
        environment: None,
    };
    let path = dir.path().join("ground.glb");
    write_glb(&spec, &path).expect("write");
    let scene = Scene::load(&path).expect("load");
    let map = common::asset("hdri/blouberg_sunrise_2_1k.hdr").unwrap_or_else(|| {
        let p = dir.path().join("sky.hdr");
        write_latlong_hdr(&p, 128, 64, |d| {
            if d.y > 0.0 {
                Vec3::new(0.6, 0.7, 1.0) * (0.5 + d.y)
            } else {
                Vec3::splat(0.1)
            }
        })
        .expect("write sky");
        p
    });
    let (env, _) = Environment::load(&map, Mapping::LatLong, 1.0, 30.0, true).expect("env");
    let acc = accel::build(&scene, Backend::default()).expect("accel");
    let size = 32;
    let mut results = Vec::new();
    for strategy in [Strategy::Bsdf, Strategy::Env, Strategy::Mis] {
        let camera = scene.camera(None, 1.0).expect("camera");
        let settings = Settings {
            max_depth: 6,
            strategy,
            sampler: SamplerKind::Random,
            seed: 3,
            threads: 2,
            ..Settings::new(camera, size, size, 64)
        };
        let out = Integrator::new(&scene, acc.as_ref(), &env, settings)
            .expect("integrator")
            .render(&|_, _| {})
            .expect("render");
        assert_eq!(out.invalid_samples, 0);
        // Means and standard errors over 4×4 blocks of 8×8 pixels (shadowed ground, sphere, sky).
        let mut blocks = Vec::new();
        for by in 0..4 {
            for bx in 0..4 {
                let (mut m, mut v) = (0f64, 0f64);
                for y in by * 8..by * 8 + 8 {
                    for x in bx * 8..bx * 8 + 8 {
                        let k = (y * size + x) as usize;
                        m += embrace::luminance(out.film.pixels[k]) as f64;
                        v += embrace::luminance(out.film.variance[k]) as f64;
                    }
                }
                blocks.push((m / 64.0, v.sqrt() / 64.0));
            }
        }
        results.push((strategy, blocks));
    }
    let mut worst = 0f64;
    for i in 0..3 {
        for j in i + 1..3 {
            for (b, (a, c)) in results[i].1.iter().zip(&results[j].1).enumerate() {
                let z = (a.0 - c.0).abs() / (a.1 * a.1 + c.1 * c.1).sqrt().max(1e-12);
                worst = worst.max(z);
                // 16 blocks × 3 pairs: 4.5σ keeps the family-wise false-alarm rate below 1e-3.
                assert!(
                    z < 4.5,
                    "{:?} vs {:?}, block {b}: {:.5} ± {:.5} vs {:.5} ± {:.5} ({z:.1}σ)",
                    results[i].0,
                    results[j].0,
                    a.0,
                    a.1,
                    c.0,
                    c.1
                );
            }
        }
    }
    eprintln!("worst block difference {worst:.2}σ");
}
