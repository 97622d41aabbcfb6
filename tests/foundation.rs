//! Issue 2's acceptance tests at library level: backend agreement, the furnace, backend-identical
//! images.

mod common;

use embrace::accel::{self, Backend};
use embrace::env::Environment;
use embrace::integrator::{Integrator, Settings, Strategy};
use embrace::sampling::SamplerKind;
use embrace::scene::Scene;
use embrace::Rgb;
use glam::Vec2;

fn settings(scene: &Scene, size: u32, spp: u32, strategy: Strategy) -> Settings {
    let camera = scene.camera(None, 1.0).expect("camera");
    Settings { strategy, sampler: SamplerKind::Random, seed: 7, threads: 2, ..Settings::new(camera, size, size, spp) }
}

/// Mean and standard error of the pixels accepted by `keep`, from the image's own variances.
fn masked_mean(film: &embrace::film::Film, keep: impl Fn(u32, u32) -> bool) -> (f64, f64, usize) {
    let (mut sum, mut var, mut n) = (0f64, 0f64, 0usize);
    for y in 0..film.height {
        for x in 0..film.width {
            if keep(x, y) {
                let k = (y * film.width + x) as usize;
                sum += film.pixels[k].x as f64;
                var += film.variance[k].x as f64;
                n += 1;
            }
        }
    }
    (sum / n as f64, var.sqrt() / n as f64, n)
}

#[test]
fn furnace_diffuse_sphere_is_its_albedo() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = Scene::load(&common::furnace_sphere(dir.path(), 0.8)).expect("load");
    let accel = accel::build(&scene, Backend::default()).expect("accel");
    let env = Environment::uniform(Rgb::ONE);
    let size = 48;
    for strategy in [Strategy::Bsdf, Strategy::Mis, Strategy::Env] {
        let s = settings(&scene, size, 16, strategy);
        let cam = s.camera;
        let out =
            Integrator::new(&scene, accel.as_ref(), &env, s).expect("integrator").render(&|_, _| {}).expect("render");
        // Classify pixels analytically against the unit sphere: interior when all four corner
        // rays hit a slightly smaller sphere, background when all four miss a slightly larger one.
        let hits_sphere = |x: f32, y: f32, r: f32| {
            let d = cam.direction(x, y, size, size);
            let oc = cam.position;
            let b = oc.dot(d);
            b * b - (oc.length_squared() - r * r) >= 0.0
        };
        let corners = |x: u32, y: u32| {
            [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)].map(|(a, b)| Vec2::new(x as f32 + a, y as f32 + b))
        };
        let interior = |x, y| corners(x, y).iter().all(|c| hits_sphere(c.x, c.y, 0.98));
        let background = |x, y| corners(x, y).iter().all(|c| !hits_sphere(c.x, c.y, 1.001));
        let (mean, se, n) = masked_mean(&out.film, interior);
        assert!(n > 300, "only {n} interior pixels");
        let tol = (3.0 * se).max(1e-5);
        eprintln!("{:?}: interior mean {mean} ± {se} over {n} pixels", strategy);
        assert!((mean - 0.8).abs() <= tol, "{strategy:?}: furnace mean {mean}, expected 0.8 ± {tol}");
        let mut bg = 0;
        for y in 0..size {
            for x in 0..size {
                if background(x, y) {
                    bg += 1;
                    assert_eq!(out.film.at(x, y), Rgb::ONE, "background pixel ({x},{y})");
                }
            }
        }
        assert!(bg > 300, "only {bg} background pixels");
        assert_eq!(out.invalid_samples, 0);
    }
}

/// Cross-checks that need both backends in one binary.
#[cfg(all(feature = "embree", feature = "obvhs"))]
mod backends {
    use super::*;
    use embrace::accel::Ray;
    use embrace::scene::procedural::{sphere_cloud, write_glb, MaterialData, SceneSpec};
    use glam::Vec3;
    use rand_core::{RngCore, SeedableRng};

    /// The mesh for the agreement test: the 100k-triangle Stanford bunny when the shared assets are
    /// present, else a procedural mesh of 60k overlapping-sphere triangles (never a silent pass).
    fn agreement_mesh(dir: &std::path::Path) -> Scene {
        if let Some(p) = common::asset("models/stanford_bunny_100k.glb") {
            return Scene::load(&p).expect("load bunny");
        }
        eprintln!("note: using a procedural 60k-triangle mesh instead");
        let spec = SceneSpec {
            meshes: vec![sphere_cloud(20, 25, 60, 0)],
            materials: vec![MaterialData::phong("m", [0.5; 3], [0.0; 3], 0.0)],
            ..Default::default()
        };
        let p = dir.join("cloud.glb");
        write_glb(&spec, &p).expect("write");
        Scene::load(&p).expect("load")
    }

    fn unit(r: &mut rand_pcg::Pcg32) -> f32 {
        (r.next_u32() >> 8) as f32 / (1u32 << 24) as f32
    }

    #[test]
    fn backends_agree_on_a_real_mesh() {
        let dir = tempfile::tempdir().expect("tempdir");
        let scene = agreement_mesh(dir.path());
        assert!(scene.triangle_count() >= 50_000, "mesh has {} triangles", scene.triangle_count());
        let a = accel::build(&scene, Backend::Embree).expect("embree");
        let b = accel::build(&scene, Backend::Obvhs).expect("obvhs");
        let cam = scene.camera(None, 1.0).expect("camera");
        let mut rng = rand_pcg::Pcg32::seed_from_u64(1);
        let mut rays = Vec::new();
        for _ in 0..50_000 {
            let d = cam.direction(unit(&mut rng) * 256.0, unit(&mut rng) * 256.0, 256, 256);
            rays.push(Ray::new(cam.position, d));
        }
        // Rays leaving random surface points in uniformly random directions, offset like the
        // integrator offsets continuation rays.
        let eps = 5e-5 * scene.bounding_sphere().1;
        let mesh_tris: Vec<(usize, usize)> =
            scene.meshes.iter().enumerate().flat_map(|(g, m)| (0..m.indices.len()).map(move |i| (g, i))).collect();
        while rays.len() < 100_000 {
            let (g, i) = mesh_tris[(rng.next_u32() as usize) % mesh_tris.len()];
            let [p0, p1, p2] = scene.meshes[g].triangle(i);
            let (mut u, mut v) = (unit(&mut rng), unit(&mut rng));
            if u + v > 1.0 {
                (u, v) = (1.0 - u, 1.0 - v);
            }
            let p = p0 + (p1 - p0) * u + (p2 - p0) * v;
            let ng = (p1 - p0).cross(p2 - p0).normalize_or_zero();
            let z = 1.0 - 2.0 * unit(&mut rng);
            let phi = 2.0 * std::f32::consts::PI * unit(&mut rng);
            let r = (1.0 - z * z).max(0.0).sqrt();
            let d = Vec3::new(r * phi.cos(), r * phi.sin(), z);
            let side = if d.dot(ng) >= 0.0 { ng } else { -ng };
            rays.push(Ray::new(p + side * eps, d));
        }
        let (mut same_hit, mut same_prim, mut both, mut hits) = (0usize, 0usize, 0usize, 0usize);
        let mut worst_dt = 0f32;
        for r in &rays {
            let (ha, hb) = (a.intersect(r), b.intersect(r));
            assert_eq!(a.occluded(r), ha.is_some());
            assert_eq!(b.occluded(r), hb.is_some());
            if ha.is_some() == hb.is_some() {
                same_hit += 1;
            }
            if let (Some(x), Some(y)) = (ha, hb) {
                both += 1;
                if (x.geom, x.prim) == (y.geom, y.prim) {
                    same_prim += 1;
                }
                worst_dt = worst_dt.max((x.t - y.t).abs() / x.t.max(1e-30));
            }
            hits += ha.is_some() as usize;
        }
        let n = rays.len() as f64;
        eprintln!("hits {hits}, same hit/miss {same_hit}, same prim {same_prim}/{both}, worst |Δt|/t {worst_dt:e}");
        assert!(hits > 30_000, "too few hits ({hits}) for the test to mean anything");
        assert!(same_hit as f64 / n >= 0.9999, "hit/miss agreement {}", same_hit as f64 / n);
        assert!(same_prim as f64 / both as f64 >= 0.999, "primitive agreement {}", same_prim as f64 / both as f64);
        assert!(worst_dt <= 1e-4, "worst relative Δt {worst_dt}");
    }

    #[test]
    fn both_backends_render_the_same_image() {
        let dir = tempfile::tempdir().expect("tempdir");
        let scene_path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/studio.glb");
        let scene = Scene::load(&scene_path).expect("load");
        let env = Environment::uniform(Rgb::new(0.9, 0.95, 1.0));
        let _ = dir;
        let mut images = Vec::new();
        for backend in [Backend::Embree, Backend::Obvhs] {
            let accel = accel::build(&scene, backend).expect("accel");
            let s = settings(&scene, 64, 4, Strategy::Mis);
            let out = Integrator::new(&scene, accel.as_ref(), &env, s)
                .expect("integrator")
                .render(&|_, _| {})
                .expect("render");
            images.push(out.film.pixels);
        }
        let same = images[0].iter().zip(&images[1]).filter(|(a, b)| a == b).count();
        let frac = same as f64 / images[0].len() as f64;
        eprintln!("bit-identical pixels: {same}/{} ({frac})", images[0].len());
        assert!(frac >= 0.999, "only {frac} of pixels are bit-identical");
    }
}

/// Embree's 16-wide packets must answer exactly as single rays, so the image does not depend on
/// whether camera rays went through packets.
#[cfg(feature = "embree")]
mod packets {
    use super::*;
    use embrace::accel::{Ray, PACKET};
    use glam::Vec3;

    #[test]
    fn packet_hits_equal_single_ray_hits() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/studio.glb");
        let scene = Scene::load(&path).expect("load");
        let acc = accel::build(&scene, Backend::Embree).expect("embree");
        assert!(acc.has_packets());
        let cam = scene.camera(None, 1.0).expect("camera");
        let mut rays = Vec::new();
        for y in 0..64 {
            for x in 0..64 {
                rays.push(Ray::new(cam.position, cam.direction(x as f32 * 4.0, y as f32 * 2.5, 256, 160)));
            }
        }
        // Incoherent packets too: rays from scattered origins in scattered directions.
        for i in 0..1024 {
            let a = i as f32 * 0.618;
            let o = Vec3::new(a.sin() * 2.0, 0.5 + (a * 1.3).cos() * 0.4, (a * 0.7).cos() * 2.0);
            rays.push(Ray::new(o, Vec3::new((a * 3.1).sin(), (a * 2.3).cos(), (a * 1.7).sin()).normalize()));
        }
        let mut out = vec![None; rays.len()];
        for (r, o) in rays.chunks(PACKET).zip(out.chunks_mut(PACKET)) {
            acc.intersect_packet(r, o);
        }
        let hits = out.iter().filter(|h| h.is_some()).count();
        assert!(hits > 2000, "only {hits} hits");
        for (r, o) in rays.iter().zip(&out) {
            assert_eq!(*o, acc.intersect(r));
        }
    }

    #[test]
    fn image_is_the_same_with_and_without_packets() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/studio.glb");
        let scene = Scene::load(&path).expect("load");
        let acc = accel::build(&scene, Backend::Embree).expect("embree");
        let env = Environment::uniform(Rgb::ONE);
        let mut images = Vec::new();
        for on in [true, false] {
            let s = settings(&scene, 32, 20, Strategy::Mis);
            let out = Integrator::new(&scene, acc.as_ref(), &env, s)
                .expect("integrator")
                .with_packets(on)
                .render(&|_, _| {})
                .expect("render");
            images.push(out.film);
        }
        assert!(images[0] == images[1], "packets changed the image");
    }
}
