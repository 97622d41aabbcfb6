//! Hits and occlusion of the obvhs backend against a brute-force search, on random soups and
//! on the degenerate scenes (identical triangles, coincident points, a huge triangle among small
//! ones, no triangles) that once broke its build or traversal.

use glam::Vec3;

use super::*;
use crate::accel::{intersect_triangle, Accel, Ray};
use crate::scene::Mesh;

/// A soup of random triangles in a box of side `scale`, so that distances of 1e-4 and below
/// matter at the small scale.
fn soup(n: usize, scale: f32, rnd: &mut impl FnMut() -> f32) -> Scene {
    let mut positions = Vec::new();
    let mut indices = Vec::new();
    for i in 0..n as u32 {
        let c = Vec3::new(rnd(), rnd(), rnd()) * scale;
        for _ in 0..3 {
            positions.push(c + (Vec3::new(rnd(), rnd(), rnd()) - 0.5) * 0.1 * scale);
        }
        indices.push([3 * i, 3 * i + 1, 3 * i + 2]);
    }
    Scene {
        path: "soup".into(),
        meshes: vec![Mesh::new(positions, indices, None, 0)],
        materials: Vec::new(),
        textures: Vec::new(),
        cutouts: Vec::new(),
        features: Default::default(),
        cameras: Vec::new(),
        bounds: (Vec3::ZERO, Vec3::splat(scale)),
        environment: None,
        lights: Vec::new(),
        warnings: Vec::new(),
    }
}

/// The nearest t over all triangles, by brute force with the shared test.
fn nearest(scene: &Scene, ray: &Ray) -> Option<f32> {
    let m = &scene.meshes[0];
    (0..m.indices.len())
        .filter_map(|i| {
            let [a, b, c] = m.triangle(i);
            intersect_triangle(ray, a, b, c).map(|h| h.0)
        })
        .min_by(f32::total_cmp)
}

#[test]
fn hits_are_the_true_nearest_and_occlusion_agrees() {
    let mut rng = crate::sampling::xorshift::XorShift64::new(0x2545_F491_4F6C_DD1D);
    let mut rnd = move || rng.next_f32();
    for scale in [1e-3f32, 1.0, 1e3] {
        let scene = soup(3000, scale, &mut rnd);
        let accel = ObvhsAccel::new(&scene).expect("build");
        let mesh = &scene.meshes[0];
        let mut hits = 0;
        for k in 0..3000 {
            // Origins on a triangle (self-hits at t ≈ 0), or anywhere in the box; directions
            // random with random lengths, or along an axis (zero components); some segments.
            let [a, b, c] = mesh.triangle(k % mesh.indices.len());
            let (u, v) = (rnd() * 0.5, rnd() * 0.5);
            let org = if k % 2 == 0 { a + (b - a) * u + (c - a) * v } else { Vec3::new(rnd(), rnd(), rnd()) * scale };
            let mut dir = (Vec3::new(rnd(), rnd(), rnd()) - 0.5) * (0.01 + 10.0 * rnd());
            if k % 5 == 0 {
                dir = Vec3::ZERO;
                dir[k % 3] = if rnd() < 0.5 { -1.0 } else { 1.0 };
            }
            let mut ray = Ray::new(org, dir);
            if k % 3 == 0 {
                ray.tfar = rnd() * scale;
            }
            if k % 7 == 0 {
                ray.tnear = rnd() * 1e-3 * scale;
            }
            let want = nearest(&scene, &ray);
            let got = accel.intersect(&ray).map(|hit| hit.t);
            assert_eq!(got.map(f32::to_bits), want.map(f32::to_bits), "scale {scale}, ray {k}: {ray:?}");
            assert_eq!(accel.occluded(&ray), want.is_some(), "scale {scale}, ray {k}: {ray:?}");
            hits += want.is_some() as usize;
        }
        assert!(hits > 500, "too few hits to mean anything: {hits}");
    }
}

#[test]
fn non_finite_rays_end_without_entering_unused_lanes() {
    // Issue 12: an infinite origin made every slab test NaN, unused lanes (then child 0, the
    // root) were entered, and the root was pushed until the 64-entry stack overflowed. The
    // integrator never traces such rays (and the entry points assert it in debug builds), so
    // the traversal is called directly here.
    use rand_core::{RngCore, SeedableRng};
    let mut rng = rand_pcg::Pcg32::seed_from_u64(12);
    let scene = soup(2000, 1.0, &mut || (rng.next_u32() >> 8) as f32 / (1u32 << 24) as f32);
    let accel = ObvhsAccel::new(&scene).expect("build");
    let bound = accel.stack_bound();
    for (org, dir) in [
        (Vec3::new(0.5, 0.5, f32::INFINITY), Vec3::NEG_Z),
        (Vec3::splat(f32::NAN), Vec3::X),
        (Vec3::splat(0.5), Vec3::new(f32::NAN, 0.0, 1.0)),
        (Vec3::splat(0.5), Vec3::new(f32::INFINITY, 1.0, 0.0)),
    ] {
        let ray = Ray::new(org, dir);
        assert!(!ray.is_valid());
        assert_eq!(accel.closest(&ray, &mut vec![(0, 0.0); bound]), None, "{ray:?}");
        assert!(!accel.any(&ray, &mut vec![0; bound]), "{ray:?}");
    }
}

/// A scene of one mesh of the given triangles.
fn scene_of(tris: &[[Vec3; 3]]) -> Scene {
    let positions = tris.iter().flatten().copied().collect();
    let indices = (0..tris.len() as u32).map(|i| [3 * i, 3 * i + 1, 3 * i + 2]).collect();
    Scene { meshes: vec![Mesh::new(positions, indices, None, 0)], ..soup(0, 1.0, &mut || 0.5) }
}

/// Traverses with a stack of exactly `stack_bound()` entries (an overflow panics), and checks
/// closest hits and occlusion against brute force.
fn agrees_with_brute_force(scene: &Scene, rays: &[Ray]) -> usize {
    let accel = ObvhsAccel::new(scene).expect("build");
    let bound = accel.stack_bound();
    let mut hits = 0;
    for ray in rays {
        let want = nearest(scene, ray);
        let got = accel.closest(ray, &mut vec![(0, 0.0); bound]).map(|i| {
            let (g, p) = accel.ids[i];
            let [a, b, c] = scene.meshes[g as usize].triangle(p as usize);
            intersect_triangle(ray, a, b, c).expect("the found triangle is hit").0
        });
        assert_eq!(got.map(f32::to_bits), want.map(f32::to_bits), "{ray:?}");
        assert_eq!(accel.any(ray, &mut vec![0; bound]), want.is_some(), "{ray:?}");
        hits += want.is_some() as usize;
    }
    hits
}

/// Rays from a ring around the origin towards points near it.
fn rays_at_origin(n: usize, radius: f32) -> Vec<Ray> {
    (0..n)
        .map(|k| {
            let a = k as f32 * 2.399_963; // the golden angle: spread without a generator
            let org = Vec3::new(a.cos(), 0.3 * (k % 7) as f32 - 0.9, a.sin()) * radius;
            let target = Vec3::new((k % 5) as f32 - 2.0, (k % 3) as f32 - 1.0, 0.0) * 0.01 * radius;
            Ray::new(org, target - org)
        })
        .collect()
}

#[test]
fn thousands_of_identical_triangles() {
    let tri = [Vec3::new(-1.0, -1.0, 0.0), Vec3::new(1.0, -1.0, 0.0), Vec3::new(0.0, 1.0, 0.0)];
    let scene = scene_of(&vec![tri; 5000]);
    let accel = ObvhsAccel::new(&scene).expect("build");
    // One cluster of 5000: a 4-ary subtree of 64-triangle leaves, log4(5000 / 64) + 1 levels.
    assert!(accel.depth <= 5, "depth {} for identical triangles", accel.depth);
    let hits = agrees_with_brute_force(&scene, &rays_at_origin(200, 3.0));
    assert!(hits > 100, "{hits}");
}

#[test]
fn a_million_coincident_points() {
    // Degenerate triangles (the loader drops them, the backend must still cope): every corner
    // at one point, so every box is that point and no split separates anything.
    let p = Vec3::new(0.25, 0.5, -0.75);
    let scene = scene_of(&vec![[p; 3]; 1_000_000 / 3]);
    let accel = ObvhsAccel::new(&scene).expect("build");
    assert!(accel.depth <= 8, "depth {}", accel.depth);
    let mut rays = rays_at_origin(50, 2.0);
    rays.extend((0..50).map(|k| Ray::new(p - Vec3::X * (1.0 + k as f32), Vec3::X)));
    assert_eq!(agrees_with_brute_force(&scene, &rays), 0);
}

#[test]
fn a_huge_triangle_among_small_ones() {
    // A 1e30-wide triangle: its own test overflows (det = inf: never hit), and its box covers
    // everything, which must not hide the small triangles' hits.
    let mut rng = rand_pcg::Pcg32::new(3, 5);
    let mut rnd = || (rand_core::RngCore::next_u32(&mut rng) >> 8) as f32 / (1u32 << 24) as f32;
    let mut tris: Vec<[Vec3; 3]> = (0..500)
        .map(|_| {
            let c = Vec3::new(rnd(), rnd(), rnd()) - 0.5;
            [c, c + Vec3::new(0.05, 0.0, 0.01), c + Vec3::new(0.0, 0.05, 0.02)]
        })
        .collect();
    tris.insert(250, [Vec3::new(-1e30, -1e30, 0.1), Vec3::new(1e30, -1e30, 0.1), Vec3::new(0.0, 1e30, 0.1)]);
    let scene = scene_of(&tris);
    let hits = agrees_with_brute_force(&scene, &rays_at_origin(400, 2.0));
    assert!(hits > 20, "{hits}");
}

#[test]
fn an_empty_scene_is_never_hit() {
    let scene = soup(0, 1.0, &mut || 0.5);
    let accel = ObvhsAccel::new(&scene).expect("build");
    let ray = Ray::new(Vec3::ZERO, Vec3::X);
    assert!(accel.intersect(&ray).is_none());
    assert!(!accel.occluded(&ray));
}
