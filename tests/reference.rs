//! Renders checked against references computed independently: an unshadowed diffuse or Phong
//! sphere under small maps in each mapping, against brute-force quadrature over every texel
//! (k×k sub-points per texel), for each strategy. The reference uses SPEC's formulas directly —
//! texel directions, solid angles and the Phong BRDF are written out here, not taken from `env/`
//! or `bsdf/` — and shares only the geometry (hit points and normals) with the renderer.

mod common;

use std::f32::consts::PI;

use embrace::accel::{self, Accel, Backend, Ray};
use embrace::env::{Environment, Mapping};
use embrace::integrator::{Integrator, Settings, Strategy};
use embrace::sampling::SamplerKind;
use embrace::scene::procedural::{uv_sphere, write_glb, MaterialData, SceneSpec};
use embrace::scene::Scene;
use embrace::Rgb;
use glam::Vec3;

const SIZE: u32 = 32;

/// A smooth sky with colour variation and a bright blob of ~25° radius.
fn sky(d: Vec3) -> Rgb {
    let blob = Vec3::new(0.5, 0.5, 0.7).normalize();
    let c = d.dot(blob);
    let glow = if c > 0.9 { 20.0 * (c - 0.9) / 0.1 } else { 0.0 };
    Rgb::new(0.4 + 0.3 * d.y, 0.5 + 0.2 * d.x, 0.6 - 0.2 * d.z) + Rgb::new(1.0, 0.8, 0.6) * glow
}

/// Texel (column, row) sub-point (fx, fy) ∈ [0,1)² → (direction, solid angle per unit texel area).
fn texel_dir(m: Mapping, w: u32, h: u32, col: u32, row: u32, fx: f32, fy: f32) -> Option<(Vec3, f32)> {
    let u = (col as f32 + fx) / w as f32;
    let v = (row as f32 + fy) / h as f32; // v down, as rows
    match m {
        Mapping::LatLong => {
            let (phi, theta) = (2.0 * PI * u, PI * v);
            let d = Vec3::new(phi.sin() * theta.sin(), theta.cos(), -phi.cos() * theta.sin());
            Some((d, 2.0 * PI * PI * theta.sin() / (w * h) as f32))
        }
        Mapping::Angular => {
            let (a, b) = (u - 0.5, (1.0 - v) - 0.5);
            let rho = 2.0 * (a * a + b * b).sqrt();
            if rho >= 1.0 || rho == 0.0 {
                return None;
            }
            let theta = PI * rho;
            let s = theta.sin() / (rho * 0.5);
            let d = Vec3::new(a * s, b * s, theta.cos());
            Some((d, 4.0 * PI * (PI * rho).sin() / rho / (w * h) as f32))
        }
        Mapping::Cube => {
            let s = w / 4;
            let (fc, fr) = (col / s, row / s);
            let a = ((col % s) as f32 + fx) / s as f32 * 2.0 - 1.0;
            let b = 1.0 - ((row % s) as f32 + fy) / s as f32 * 2.0;
            let d = match (fc, fr) {
                (0, 1) => Vec3::new(-1.0, b, -a),
                (1, 1) => Vec3::new(a, b, -1.0),
                (2, 1) => Vec3::new(1.0, b, a),
                (3, 1) => Vec3::new(-a, b, 1.0),
                (1, 0) => Vec3::new(a, 1.0, b),
                (1, 2) => Vec3::new(a, -1.0, -b),
                _ => return None,
            };
            let da = 2.0 / s as f32;
            Some((d.normalize(), (1.0 + a * a + b * b).powf(-1.5) * da * da))
        }
    }
}

struct Map {
    mapping: Mapping,
    w: u32,
    h: u32,
    texels: Vec<Rgb>,
}

fn make_map(mapping: Mapping) -> Map {
    let (w, h) = match mapping {
        Mapping::LatLong => (32, 16),
        Mapping::Angular => (24, 24),
        Mapping::Cube => (32, 24),
    };
    let mut texels = vec![Rgb::ZERO; (w * h) as usize];
    for row in 0..h {
        for col in 0..w {
            if let Some((d, _)) = texel_dir(mapping, w, h, col, row, 0.5, 0.5) {
                texels[(row * w + col) as usize] = sky(d);
            }
        }
    }
    Map { mapping, w, h, texels }
}

/// (direction, radiance × solid angle) at k×k sub-points of every texel that maps to the sphere.
fn quadrature(map: &Map, k: u32) -> Vec<(Vec3, Rgb)> {
    let mut q = Vec::new();
    for row in 0..map.h {
        for col in 0..map.w {
            let l = map.texels[(row * map.w + col) as usize];
            for j in 0..k {
                for i in 0..k {
                    let (fx, fy) = ((i as f32 + 0.5) / k as f32, (j as f32 + 0.5) / k as f32);
                    if let Some((d, dw)) = texel_dir(map.mapping, map.w, map.h, col, row, fx, fy) {
                        q.push((d, l * dw / (k * k) as f32));
                    }
                }
            }
        }
    }
    q
}

/// SPEC section 4's Phong BRDF, written out independently of `bsdf/`.
fn phong(rd: Rgb, rs: Rgb, n: f32, normal: Vec3, wo: Vec3, wi: Vec3) -> Rgb {
    let r = 2.0 * normal.dot(wo) * normal - wo;
    let c = r.dot(wi).max(0.0);
    rd / PI + rs * (n + 2.0) / (2.0 * PI) * c.powf(n)
}

struct Case {
    name: &'static str,
    rd: Rgb,
    rs: Rgb,
    n: f32,
}

fn sphere_scene(dir: &std::path::Path, c: &Case) -> Scene {
    let spec = SceneSpec {
        meshes: vec![uv_sphere(Vec3::ZERO, 1.0, 64, 128, true, 0)],
        materials: vec![MaterialData::phong(c.name, c.rd.to_array(), c.rs.to_array(), c.n)],
        ..Default::default()
    };
    let p = dir.join(format!("{}.glb", c.name));
    write_glb(&spec, &p).expect("write scene");
    Scene::load(&p).expect("load scene")
}

/// Reference mean over the interior pixels (3×3 sub-pixel points each) and the pixel list.
fn reference(scene: &Scene, acc: &dyn Accel, c: &Case, q: &[(Vec3, Rgb)]) -> (f64, Vec<(u32, u32)>) {
    let cam = scene.camera(None, 1.0).expect("camera");
    let mut pixels = Vec::new();
    let mut total = 0f64;
    for y in 0..SIZE {
        for x in 0..SIZE {
            let mut vals = Vec::new();
            let mut all_hit = true;
            for j in 0..3 {
                for i in 0..3 {
                    let (px, py) = (x as f32 + (i as f32 + 0.5) / 3.0, y as f32 + (j as f32 + 0.5) / 3.0);
                    let d = cam.direction(px, py, SIZE, SIZE);
                    let Some(hit) = acc.intersect(&Ray::new(cam.position, d)) else {
                        all_hit = false;
                        break;
                    };
                    let mesh = &scene.meshes[hit.geom as usize];
                    let [i0, i1, i2] = mesh.indices[hit.prim as usize];
                    let nrm = mesh.normals.as_ref().expect("normals");
                    let w = 1.0 - hit.u - hit.v;
                    let ns = (nrm[i0 as usize] * w + nrm[i1 as usize] * hit.u + nrm[i2 as usize] * hit.v).normalize();
                    let ng = if hit.ng.dot(d) > 0.0 { -hit.ng } else { hit.ng };
                    let wo = -d;
                    let mut l = Rgb::ZERO;
                    for &(wi, lw) in q {
                        let cos = ns.dot(wi);
                        if cos > 0.0 && ng.dot(wi) > 0.0 {
                            l += phong(c.rd, c.rs, c.n, ns, wo, wi) * cos * lw;
                        }
                    }
                    vals.push(l.x as f64);
                }
                if !all_hit {
                    break;
                }
            }
            // Interior: all sub-points hit, and the pixel is away from the silhouette.
            if all_hit {
                let centre = cam.direction(x as f32 + 0.5, y as f32 + 0.5, SIZE, SIZE);
                let b = cam.position.dot(centre);
                let disc = b * b - (cam.position.length_squared() - 0.9 * 0.9);
                if disc > 0.0 {
                    pixels.push((x, y));
                    total += vals.iter().sum::<f64>() / vals.len() as f64;
                }
            }
        }
    }
    (total / pixels.len() as f64, pixels)
}

fn check_case(c: &Case, mappings: &[Mapping], strategies: &[Strategy], spp: u32) {
    // REF_SPP=1024 (with --release) runs a sharper version of the same check by hand.
    let spp = std::env::var("REF_SPP").ok().and_then(|v| v.parse().ok()).unwrap_or(spp);
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = sphere_scene(dir.path(), c);
    let acc = accel::build(&scene, Backend::default()).expect("accel");
    for &mapping in mappings {
        let map = make_map(mapping);
        // Sub-points per texel side: fine enough to resolve the lobe (width ≈ sqrt(2/n) rad).
        let texel_angle = PI / map.h as f32;
        let lobe = if c.n > 2.0 { (2.0 / c.n).sqrt() } else { 1.0 };
        let k = ((4.0 * texel_angle / lobe).ceil() as u32).clamp(3, 10);
        let q = quadrature(&map, k);
        let (want, pixels) = reference(&scene, acc.as_ref(), c, &q);
        assert!(pixels.len() > 150, "only {} interior pixels", pixels.len());
        let env = Environment::from_texels(map.w as usize, map.h as usize, map.texels.clone(), mapping, 1.0, 0.0)
            .expect("env");
        for &strategy in strategies {
            let camera = scene.camera(None, 1.0).expect("camera");
            let settings = Settings {
                strategy,
                sampler: SamplerKind::Random,
                seed: 11,
                threads: 2,
                ..Settings::new(camera, SIZE, SIZE, spp)
            };
            let out = Integrator::new(&scene, acc.as_ref(), &env, settings)
                .expect("integrator")
                .render(&|_, _| {})
                .expect("render");
            let n = pixels.len() as f64;
            let got = pixels.iter().map(|&(x, y)| out.film.at(x, y).x as f64).sum::<f64>() / n;
            let var: f64 = pixels.iter().map(|&(x, y)| out.film.variance[(y * SIZE + x) as usize].x as f64).sum();
            let se = var.sqrt() / n;
            let tol = (3.0 * se).max(0.01 * want);
            eprintln!(
                "{} {:?} {:?}: render {got:.5} ± {se:.5}, reference {want:.5} (k={k}), rel. error {:+.3}%",
                c.name,
                mapping,
                strategy,
                100.0 * (got - want) / want
            );
            assert!(
                (got - want).abs() <= tol,
                "{} {mapping:?} {strategy:?}: {got} vs reference {want} (tol {tol})",
                c.name
            );
            assert_eq!(out.invalid_samples, 0);
        }
    }
}

const ALL_MAPPINGS: [Mapping; 3] = [Mapping::LatLong, Mapping::Angular, Mapping::Cube];
const ALL_STRATEGIES: [Strategy; 4] = [Strategy::Bsdf, Strategy::Env, Strategy::Mis, Strategy::Product];

#[test]
fn diffuse_sphere_matches_quadrature_in_every_mapping_and_strategy() {
    let c = Case { name: "diffuse", rd: Rgb::splat(0.7), rs: Rgb::ZERO, n: 0.0 };
    check_case(&c, &ALL_MAPPINGS, &ALL_STRATEGIES, 128);
}

#[test]
fn phong_sphere_n1_matches_quadrature() {
    let c = Case { name: "phong1", rd: Rgb::splat(0.3), rs: Rgb::splat(0.5), n: 1.0 };
    check_case(&c, &ALL_MAPPINGS, &ALL_STRATEGIES, 128);
}

#[test]
fn phong_sphere_n20_matches_quadrature() {
    let c = Case { name: "phong20", rd: Rgb::splat(0.3), rs: Rgb::splat(0.5), n: 20.0 };
    check_case(&c, &ALL_MAPPINGS, &ALL_STRATEGIES, 192);
}

#[test]
fn phong_sphere_n200_matches_quadrature() {
    let c = Case { name: "phong200", rd: Rgb::splat(0.2), rs: Rgb::splat(0.7), n: 200.0 };
    check_case(&c, &ALL_MAPPINGS, &ALL_STRATEGIES, 256);
}
