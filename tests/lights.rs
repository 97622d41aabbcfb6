//! Exact references for the scene's own lights (issue: lights the scene brings): a point, a spot
//! and a directional light over a Lambertian plane in closed form, an emissive quad by Lambert's
//! polygon formula, 10⁴ small emitters against one quad of the same shape and power, and the
//! linearity of map + lights. Each test renders a small image through the integrator of a scene
//! built in code, with a fixed seed, and compares pixel (or block) means with z-scores from the
//! film's own variance; each also shows that a wrong reference would be rejected.

use embrace::accel::{self, Backend};
use embrace::bsdf::Material;
use embrace::env::{Environment, Mapping};
use embrace::film::Film;
use embrace::integrator::{Integrator, Settings, Strategy};
use embrace::sampling::SamplerKind;
use embrace::scene::{Camera, Mesh, Punctual, PunctualLight, Scene};
use embrace::Rgb;
use glam::Vec3;
use std::f32::consts::PI;

const RHO: f32 = 0.6;
/// Half side of the ground square and of the orthographic view of it.
const HALF: f32 = 2.0;
const W: u32 = 24;
/// Samples per pixel of the exact references.
const SPP: u32 = 64;

fn lambertian(name: &str, rho: f32) -> Material {
    Material {
        name: name.into(),
        rho_d: Rgb::splat(rho),
        rho_s: Rgb::ZERO,
        exponent: 0.0,
        pbr: None,
        ..Default::default()
    }
}

/// A square of half side `half` at height `y`, facing +Y (`up`) or −Y, as two triangles split
/// into an n×n grid of cells (2n² triangles).
fn square(center: Vec3, half: f32, up: bool, n: u32, material: u32) -> Mesh {
    let mut positions = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            let x = center.x - half + 2.0 * half * i as f32 / n as f32;
            let z = center.z - half + 2.0 * half * j as f32 / n as f32;
            positions.push(Vec3::new(x, center.y, z));
        }
    }
    let mut indices = Vec::new();
    let at = |i: u32, j: u32| j * (n + 1) + i;
    for j in 0..n {
        for i in 0..n {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            // (v1 − v0) × (v2 − v0) along +Y for [a, d, c] and [a, c, b] (x right, z towards us).
            if up {
                indices.push([a, d, c]);
                indices.push([a, c, b]);
            } else {
                indices.push([a, c, d]);
                indices.push([a, b, c]);
            }
        }
    }
    Mesh::new(positions, indices, None, material)
}

/// The ground (material 0, Lambertian ρ), plus `extra` meshes and `lights`, with materials
/// `materials` after the ground's.
fn scene(extra: Vec<Mesh>, materials: Vec<Material>, lights: Vec<Punctual>) -> Scene {
    let mut meshes = vec![square(Vec3::ZERO, HALF, true, 1, 0)];
    meshes.extend(extra);
    let mut all = vec![lambertian("ground", RHO)];
    all.extend(materials);
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for m in &meshes {
        for &p in &m.positions {
            lo = lo.min(p);
            hi = hi.max(p);
        }
    }
    Scene {
        path: "lights-test".into(),
        meshes,
        materials: all,
        textures: Vec::new(),
        cutouts: Vec::new(),
        features: Default::default(),
        cameras: Vec::new(),
        bounds: (lo, hi),
        environment: None,
        lights: lights
            .into_iter()
            .enumerate()
            .map(|(i, light)| PunctualLight { name: format!("light {i}"), light })
            .collect(),
        warnings: Vec::new(),
    }
}

/// An orthographic camera looking straight down at the ground, covering it (+X right, −Z up).
fn top_camera() -> Camera {
    Camera {
        position: Vec3::new(0.0, 10.0, 0.0),
        right: Vec3::X,
        up: Vec3::NEG_Z,
        forward: Vec3::NEG_Y,
        yfov: 0.5,
        ortho: Some(HALF),
    }
}

fn render(scene: &Scene, env: &Environment, strategy: Strategy, spp: u32, seed: u64) -> Film {
    let acc = accel::build(scene, Backend::default()).expect("accel");
    let settings = Settings {
        strategy,
        sampler: SamplerKind::Random,
        max_depth: 4,
        seed,
        threads: 2,
        ..Settings::new(top_camera(), W, W, spp)
    };
    Integrator::new(scene, acc.as_ref(), env, settings).expect("integrator").render(&|_, _| {}).expect("render").film
}

/// The ground point at the centre of sub-pixel (sx, sy) of 4×4 in pixel (x, y).
fn ground_point(x: u32, y: u32, sx: u32, sy: u32) -> Vec3 {
    let cam = top_camera();
    let (o, _) =
        cam.ray_with(cam.half_tan(), x as f32 + (sx as f32 + 0.5) / 4.0, y as f32 + (sy as f32 + 0.5) / 4.0, W, W);
    Vec3::new(o.x, 0.0, o.z)
}

/// Each pixel's mean of `radiance` at ground points (4×4 of them) and their variance, the
/// spread a jittered camera ray alone gives a pixel sample.
fn reference(radiance: impl Fn(Vec3) -> f32) -> Vec<(f32, f32)> {
    let mut out = Vec::new();
    for y in 0..W {
        for x in 0..W {
            let (mut s, mut q) = (0.0f64, 0.0f64);
            for sy in 0..4 {
                for sx in 0..4 {
                    let r = radiance(ground_point(x, y, sx, sy)) as f64;
                    s += r;
                    q += r * r;
                }
            }
            let mean = s / 16.0;
            out.push((mean as f32, (q / 16.0 - mean * mean).max(0.0) as f32));
        }
    }
    out
}

/// The variance of pixel `i`'s mean: the film's estimate, but at least the spread of the
/// reference within the pixel over `spp` (a light sampled without noise leaves only the
/// camera's jitter, and `spp` samples can all fall on one side of an edge).
fn pixel_var(film: &Film, reference: &[(f32, f32)], spp: u32, i: usize) -> f64 {
    (film.variance[i].y as f64).max(reference[i].1 as f64 / spp as f64).max(1e-14)
}

/// The largest |z| of pixel means (green channel) against `reference` (scaled by `scale`),
/// over the pixels `skip` leaves, and the z of their total.
fn z_scores(film: &Film, reference: &[(f32, f32)], scale: f32, spp: u32, skip: impl Fn(usize) -> bool) -> (f64, f64) {
    let (mut worst, mut diff, mut var) = (0.0f64, 0.0f64, 0.0f64);
    for (i, &(r, _)) in reference.iter().enumerate() {
        if skip(i) {
            continue;
        }
        let v = pixel_var(film, reference, spp, i);
        let d = film.pixels[i].y as f64 - (r * scale) as f64;
        worst = worst.max(d.abs() / v.sqrt());
        diff += d;
        var += v;
    }
    (worst, diff.abs() / var.sqrt())
}

/// The worst pixel |z| (with t-tails: at 64 spp, |z| > 5.5 has probability ~10⁻⁶ a pixel).
fn worst_z(film: &Film, reference: &[(f32, f32)], spp: u32, skip: impl Fn(usize) -> bool) -> f64 {
    z_scores(film, reference, 1.0, spp, skip).0
}

fn black() -> Environment {
    Environment::uniform(Rgb::ZERO)
}

#[test]
fn a_point_light_over_a_plane_gives_rho_over_pi_i_cos_over_r_squared() {
    let (h, i) = (1.5f32, 3.0f32);
    let s =
        scene(vec![], vec![], vec![Punctual::Point { position: Vec3::new(0.3, h, -0.2), intensity: Rgb::splat(i) }]);
    let exact = |p: Vec3| {
        let d = Vec3::new(0.3, h, -0.2) - p;
        RHO / PI * i * (d.y / d.length()) / d.length_squared()
    };
    for strategy in [Strategy::Bsdf, Strategy::Mis] {
        let film = render(&s, &black(), strategy, SPP, 1);
        let z = worst_z(&film, &reference(exact), SPP, |_| false);
        assert!(z < 5.5, "{strategy}: worst |z| {z:.2}");
        let z = worst_z(&film, &reference(|p| exact(p) * (p - Vec3::new(0.3, h, -0.2)).length() / h), SPP, |_| false);
        assert!(z > 8.0, "{strategy}: a reference without cos θ passes (|z| {z:.2})");
    }
}

#[test]
fn a_spot_light_is_the_point_inside_its_inner_cone_zero_outside_and_gltf_falloff_between() {
    let (h, i) = (1.2f32, 2.0f32);
    let (inner, outer) = (25f32.to_radians(), 40f32.to_radians());
    let light = Punctual::Spot {
        position: Vec3::new(0.0, h, 0.0),
        direction: Vec3::NEG_Y,
        intensity: Rgb::splat(i),
        cos_inner: inner.cos(),
        cos_outer: outer.cos(),
    };
    let s = scene(vec![], vec![], vec![light]);
    // glTF's falloff t² (`power` 2), or a linear one (`power` 1, a wrong reference).
    let exact = |p: Vec3, power: i32| {
        let d = Vec3::new(0.0, h, 0.0) - p;
        let cos = d.y / d.length();
        let t = ((cos - outer.cos()) / (inner.cos() - outer.cos())).clamp(0.0, 1.0);
        RHO / PI * i * t.powi(power) * cos / d.length_squared()
    };
    let film = render(&s, &black(), Strategy::Mis, SPP, 2);
    let z = worst_z(&film, &reference(|p| exact(p, 2)), SPP, |_| false);
    assert!(z < 5.5, "worst |z| {z:.2}");
    // Some pixels are dark (outside the outer cone), some inside the inner one.
    assert!(film.pixels[0].y == 0.0 && film.pixels[(W * W / 2 + W / 2) as usize].y > 0.0);
    let z = worst_z(&film, &reference(|p| exact(p, 1)), SPP, |_| false);
    assert!(z > 8.0, "a linear falloff passes (|z| {z:.2})");
}

#[test]
fn a_directional_light_on_a_plane_gives_rho_over_pi_e_cos() {
    let dir = Vec3::new(0.4, -1.0, 0.3).normalize();
    let e = 2.5;
    let s = scene(vec![], vec![], vec![Punctual::Directional { direction: dir, irradiance: Rgb::splat(e) }]);
    for strategy in [Strategy::Bsdf, Strategy::Env] {
        let film = render(&s, &black(), strategy, 4, 3);
        let z = worst_z(&film, &reference(|_| RHO / PI * e * -dir.y), 4, |_| false);
        assert!(z < 5.5, "{strategy}: worst |z| {z:.2}");
        let z = worst_z(&film, &reference(|_| RHO / PI * e), 4, |_| false);
        assert!(z > 8.0, "{strategy}: a reference without cos θ passes (|z| {z:.2})");
    }
}

/// Lambert's formula: the irradiance at `p` (normal +Y) from a polygon of radiance 1, E =
/// ½ Σ γ_i (R_i × R_{i+1})·n / |R_i × R_{i+1}|, R_i the unit directions to its corners.
fn polygon_irradiance(p: Vec3, corners: &[Vec3]) -> f32 {
    let mut e = 0.0f64;
    for k in 0..corners.len() {
        let a = (corners[k] - p).normalize().as_dvec3();
        let b = (corners[(k + 1) % corners.len()] - p).normalize().as_dvec3();
        let c = a.cross(b);
        let gamma = a.dot(b).clamp(-1.0, 1.0).acos();
        e += gamma * c.y / c.length();
    }
    (0.5 * e).abs() as f32
}

/// The quad light of the emitter tests: half side 0.5 at height 1, facing down, over (0.2, 0, 0.1).
const QUAD_C: Vec3 = Vec3::new(0.2, 1.0, 0.1);
const QUAD_HALF: f32 = 0.5;
const LE: f32 = 4.0;

fn quad_corners() -> [Vec3; 4] {
    let (c, h) = (QUAD_C, QUAD_HALF);
    [
        Vec3::new(c.x - h, c.y, c.z - h),
        Vec3::new(c.x + h, c.y, c.z - h),
        Vec3::new(c.x + h, c.y, c.z + h),
        Vec3::new(c.x - h, c.y, c.z + h),
    ]
}

fn emitter_material() -> Material {
    Material { emission: Rgb::splat(LE), ..lambertian("light", 0.0) }
}

/// Whether pixel `i`'s footprint meets the quad (its camera rays may hit the quad's back).
fn under_quad(i: usize) -> bool {
    let (x, y) = (i as u32 % W, i as u32 / W);
    (0..4).flat_map(|a| (0..4).map(move |b| (a, b))).any(|(a, b)| {
        let p = ground_point(x, y, a, b);
        let m = QUAD_HALF + 2.0 * HALF / W as f32;
        (p.x - QUAD_C.x).abs() < m && (p.z - QUAD_C.z).abs() < m
    })
}

fn quad_reference() -> Vec<(f32, f32)> {
    reference(|p| RHO / PI * LE * polygon_irradiance(p, &quad_corners()))
}

#[test]
fn an_emissive_quad_lights_a_plane_as_lamberts_polygon_formula_says_and_its_back_is_dark() {
    let s = scene(vec![square(QUAD_C, QUAD_HALF, false, 1, 1)], vec![emitter_material()], vec![]);
    let reference = quad_reference();
    for strategy in [Strategy::Mis, Strategy::Env, Strategy::Bsdf] {
        let film = render(&s, &black(), strategy, SPP, 4);
        let (z, total) = z_scores(&film, &reference, 1.0, SPP, under_quad);
        eprintln!("{strategy}: worst pixel |z| {z:.2}, total's |z| {total:.2}");
        // Under `bsdf` most of a far pixel's 64 samples miss the light: its sample variance
        // says little (all may miss), so only the total is tested there.
        let z = if strategy == Strategy::Bsdf { 0.0 } else { z };
        assert!(z < 5.5 && total < 4.0, "{strategy}: worst pixel |z| {z:.2}, total's |z| {total:.2}");
        // The camera sees the quad's back: black (emission is one-sided).
        let centre = ((W / 2) * W + (W / 2)) as usize;
        assert_eq!(film.pixels[centre], Rgb::ZERO, "{strategy}: the back of the emitter shines");
        if strategy == Strategy::Mis {
            let (_, z) = z_scores(&film, &reference, 1.03, SPP, under_quad);
            assert!(z > 8.0, "a reference 3 % too bright passes (total's |z| {z:.2})");
        }
    }
}

/// The relative RMSE of `film` against `reference` over the pixels not under the quad.
fn rel_rmse(film: &Film, reference: &[(f32, f32)]) -> f64 {
    let (mut se, mut n) = (0.0f64, 0.0f64);
    for (i, (&(r, _), p)) in reference.iter().zip(&film.pixels).enumerate() {
        if under_quad(i) || r <= 0.0 {
            continue;
        }
        se += ((p.y as f64 - r as f64) / r as f64).powi(2);
        n += 1.0;
    }
    (se / n).sqrt()
}

#[test]
fn ten_thousand_small_emitters_render_as_one_quad_of_the_same_power_at_about_its_noise() {
    let one = scene(vec![square(QUAD_C, QUAD_HALF, false, 1, 1)], vec![emitter_material()], vec![]);
    // 2·71² = 10 082 triangles, all through the light tree.
    let many = scene(vec![square(QUAD_C, QUAD_HALF, false, 71, 1)], vec![emitter_material()], vec![]);
    let reference = quad_reference();
    let spp = 32;
    let (a, b) = (render(&one, &black(), Strategy::Mis, spp, 5), render(&many, &black(), Strategy::Mis, spp, 6));
    // At 32 spp a pixel's |z| > 6 has probability ~10⁻⁶ (Student's t, 31 degrees of freedom).
    let (zb, total) = z_scores(&b, &reference, 1.0, spp, under_quad);
    eprintln!("10⁴ emitters: worst pixel |z| {zb:.2}, total's |z| {total:.2}");
    assert!(zb < 6.0 && total < 4.0, "10⁴ emitters against Lambert's formula: worst |z| {zb:.2}, total {total:.2}");
    let (ea, eb) = (rel_rmse(&a, &reference), rel_rmse(&b, &reference));
    eprintln!("relative RMSE at {spp} spp: one quad {ea:.4}, 10⁴ triangles {eb:.4}");
    assert!(eb <= 1.5 * ea, "the tree's relative RMSE {eb:.4} is over 1.5× the quad's {ea:.4}");
}

/// A 32×16 sky with a bright patch.
fn sky() -> Environment {
    let (w, h) = (32, 16);
    let mut t = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let mut c = if y < h / 2 { Rgb::new(0.3, 0.4, 0.6) } else { Rgb::splat(0.05) };
            if (3..5).contains(&y) && (10..13).contains(&x) {
                c = Rgb::splat(20.0);
            }
            t.push(c);
        }
    }
    Environment::from_texels(w, h, t, Mapping::LatLong, 1.0, 0.0).expect("sky")
}

/// Block means (4×4 blocks) of the green channel and their variances.
fn blocks(film: &Film) -> Vec<(f64, f64)> {
    let b = W / 4;
    let mut out = vec![(0.0, 0.0); 16];
    for y in 0..W {
        for x in 0..W {
            let k = ((y / b) * 4 + x / b) as usize;
            let i = (y * W + x) as usize;
            out[k].0 += film.pixels[i].y as f64 / (b * b) as f64;
            out[k].1 += film.variance[i].y as f64 / ((b * b) as f64).powi(2);
        }
    }
    out
}

#[test]
fn map_plus_lights_is_the_sum_of_the_map_alone_and_the_lights_alone() {
    let quad = || vec![square(QUAD_C, QUAD_HALF, false, 1, 1)];
    let point = vec![Punctual::Point { position: Vec3::new(-1.0, 0.8, 0.5), intensity: Rgb::splat(1.5) }];
    let both = scene(quad(), vec![emitter_material()], point.clone());
    let dark_quad = scene(quad(), vec![lambertian("light", 0.0)], vec![]);
    let spp = 32;
    for strategy in [Strategy::Mis, Strategy::Env] {
        let all = blocks(&render(&both, &sky(), strategy, spp, 7));
        let map = blocks(&render(&dark_quad, &sky(), strategy, spp, 8));
        let lights = blocks(&render(&both, &black(), strategy, spp, 9));
        let mut worst = 0.0f64;
        let mut worst_without_lights = 0.0f64;
        for ((a, m), l) in all.iter().zip(&map).zip(&lights) {
            let se = (a.1 + m.1 + l.1).sqrt().max(1e-9);
            worst = worst.max((a.0 - m.0 - l.0).abs() / se);
            worst_without_lights = worst_without_lights.max((a.0 - m.0).abs() / (a.1 + m.1).sqrt().max(1e-9));
        }
        eprintln!("{strategy}: linearity worst |z| {worst:.2}");
        assert!(worst < 4.5, "{strategy}: render(map + lights) ≠ render(map) + render(lights): |z| {worst:.2}");
        assert!(worst_without_lights > 8.0, "{strategy}: the lights change nothing (|z| {worst_without_lights:.2})");
    }
}

/// A sky brightening smoothly towards the zenith, without a sun: its light samples (drawn by
/// luminance, uncompensated) and the BRDF's compete over the whole hemisphere, so that both MIS
/// weights of a direction matter everywhere.
fn gradient_sky() -> Environment {
    let (w, h) = (16, 8);
    let t = (0..w * h).map(|i| Rgb::splat(0.1 + 1.5 * (1.0 - (i / w) as f32 / h as f32))).collect();
    Environment::from_texels(w, h, t, Mapping::LatLong, 1.0, 0.0).expect("sky")
}

#[test]
fn mis_weighs_map_and_emitters_by_the_light_choice_of_the_hit_the_brdf_sample_left() {
    // The map's and the quad's share of the light samples changes across the ground (the point
    // light and the quad dominate below them, the map far from them). A BRDF sample that finds
    // the map or the quad must be weighed against the light density of its own hit, share
    // included: weighed with another share, MIS no longer sums to one and `mis` departs from
    // `bsdf` (where the map and the quad are found only by BRDF samples) by several per cent.
    let point = vec![Punctual::Point { position: Vec3::new(-1.2, 0.6, 0.8), intensity: Rgb::splat(2.0) }];
    let s = scene(vec![square(QUAD_C, QUAD_HALF, false, 1, 1)], vec![emitter_material()], point);
    let sky = gradient_sky();
    let film = |strategy, seed| {
        let acc = accel::build(&s, Backend::default()).expect("accel");
        let settings = Settings {
            strategy,
            compensate: false,
            sampler: SamplerKind::Random,
            max_depth: 3,
            seed,
            threads: 2,
            ..Settings::new(top_camera(), W, W, 64)
        };
        Integrator::new(&s, acc.as_ref(), &sky, settings).expect("integrator").render(&|_, _| {}).expect("render").film
    };
    let mis = blocks(&film(Strategy::Mis, 21));
    let bsdf = blocks(&film(Strategy::Bsdf, 22));
    let mut worst = 0.0f64;
    for (m, b) in mis.iter().zip(&bsdf) {
        worst = worst.max((m.0 - b.0).abs() / (m.1 + b.1).sqrt().max(1e-12));
    }
    eprintln!("mis against bsdf: worst block |z| {worst:.2}");
    assert!(worst < 4.5, "mis ≠ bsdf under a map, a point light and an emitter: |z| {worst:.2}");
}

/// A square emitter facing the camera (material black, radiance LE), turned 30° about Y so
/// that its edges cross pixels at every offset: with a black map and the ground under its back,
/// pixel i sees exactly LE × the fraction of its footprint the square covers.
fn facing_square() -> (Mesh, [Vec3; 4]) {
    let (c, h, (s, co)) = (Vec3::new(0.13, 1.0, -0.07), 0.9, 0.5f32.sin_cos());
    let turn = |dx: f32, dz: f32| c + Vec3::new(dx * co - dz * s, 0.0, dx * s + dz * co);
    let corners = [turn(-h, -h), turn(h, -h), turn(h, h), turn(-h, h)];
    // (v1 − v0) × (v2 − v0) along +Y, towards the camera, as `square`'s faces up.
    let mesh = Mesh::new(corners.to_vec(), vec![[0, 3, 2], [0, 2, 1]], None, 1);
    (mesh, corners)
}

/// The fraction of pixel (x, y) inside the convex polygon `poly` (pixel coordinates, either
/// orientation): the pixel square clipped by each of its edges' half-planes, then its area.
fn coverage(x: u32, y: u32, poly: &[(f64, f64)]) -> f64 {
    let area = |p: &[(f64, f64)]| {
        (0..p.len()).map(|i| p[i].0 * p[(i + 1) % p.len()].1 - p[(i + 1) % p.len()].0 * p[i].1).sum::<f64>() / 2.0
    };
    let sign = area(poly).signum();
    let (x, y) = (x as f64, y as f64);
    let mut clip = vec![(x, y), (x + 1.0, y), (x + 1.0, y + 1.0), (x, y + 1.0)];
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
        let side = |p: (f64, f64)| sign * ((b.0 - a.0) * (p.1 - a.1) - (b.1 - a.1) * (p.0 - a.0));
        let mut next = Vec::new();
        for j in 0..clip.len() {
            let (p, q) = (clip[j], clip[(j + 1) % clip.len()]);
            let (sp, sq) = (side(p), side(q));
            if sp >= 0.0 {
                next.push(p);
            }
            if (sp >= 0.0) != (sq >= 0.0) {
                let t = sp / (sp - sq);
                next.push((p.0 + t * (q.0 - p.0), p.1 + t * (q.1 - p.1)));
            }
        }
        clip = next;
        if clip.is_empty() {
            return 0.0;
        }
    }
    area(&clip).abs()
}

#[test]
fn edge_rays_see_an_emitters_edge_unbiased_and_with_a_kth_of_the_noise() {
    let (mesh, corners) = facing_square();
    let s = scene(vec![mesh], vec![emitter_material()], vec![]);
    // The orthographic top camera maps pixel (px, py) to ground (x, z) affinely: invert it.
    let cam = top_camera();
    let at = |px: f32, py: f32| cam.ray_with(cam.half_tan(), px, py, W, W).0;
    let (o, ex, ey) = (at(0.0, 0.0), at(1.0, 0.0) - at(0.0, 0.0), at(0.0, 1.0) - at(0.0, 0.0));
    let det = (ex.x * ey.z - ex.z * ey.x) as f64;
    let poly: Vec<(f64, f64)> = corners
        .iter()
        .map(|c| {
            let (dx, dz) = ((c.x - o.x) as f64, (c.z - o.z) as f64);
            ((dx * ey.z as f64 - dz * ey.x as f64) / det, (ex.x as f64 * dz - ex.z as f64 * dx) / det)
        })
        .collect();
    let reference: Vec<f64> = (0..W * W).map(|i| LE as f64 * coverage(i % W, i / W, &poly)).collect();
    let edge: Vec<usize> = (0..reference.len()).filter(|&i| reference[i] > 0.0 && reference[i] < LE as f64).collect();
    assert!(edge.len() > 2 * W as usize, "{} pixels on the square's edge", edge.len());
    let spp = 32;
    let film = |k: u32| {
        let acc = accel::build(&s, Backend::default()).expect("accel");
        let settings = Settings {
            sampler: SamplerKind::Random,
            max_depth: 4,
            seed: 11,
            threads: 2,
            edge_rays: k,
            ..Settings::new(top_camera(), W, W, spp)
        };
        Integrator::new(&s, acc.as_ref(), &black(), settings)
            .expect("integrator")
            .render(&|_, _| {})
            .expect("render")
            .film
    };
    // Per edge pixel: the squared error, and the z of the summed error from the film's variance.
    let errors = |f: &Film, scale: f64| {
        let (mut se, mut diff, mut var) = (0.0, 0.0, 0.0);
        for &i in &edge {
            let d = f.pixels[i].y as f64 - scale * reference[i];
            se += d * d;
            diff += d;
            var += (f.variance[i].y as f64).max(1e-14);
        }
        (se, diff.abs() / var.sqrt())
    };
    let (one, eight) = (film(1), film(8));
    let ((se1, z1), (se8, z8)) = (errors(&one, 1.0), errors(&eight, 1.0));
    eprintln!("edge pixels {}: squared error K=1 {se1:.4}, K=8 {se8:.4}; total's |z| {z1:.2}, {z8:.2}", edge.len());
    assert!(z1 < 4.0 && z8 < 4.0, "edge pixels' total against their coverage: |z| {z1:.2} (K=1), {z8:.2} (K=8)");
    // Independent rays: K = 8 divides each edge pixel's variance by 8; over the 57 edge pixels the
    // ratio of the summed squared errors stays well inside 2× of 1/8.
    assert!(se8 < 0.25 * se1, "K=8's squared error {se8:.4} is not under a quarter of K=1's {se1:.4}");
    let (_, z) = errors(&eight, 1.05);
    assert!(z > 6.0, "a coverage 5 % too bright passes (total's |z| {z:.2})");
    // Away from the edge the image is the same, K or not: the probes see no edge there.
    for i in (0..reference.len()).filter(|i| !edge.contains(i)) {
        let (a, b) = (one.pixels[i].y as f64, eight.pixels[i].y as f64);
        assert!(
            (a - reference[i]).abs() < 1e-4 && (b - reference[i]).abs() < 1e-4,
            "pixel {i}: {a}, {b} against {}",
            reference[i]
        );
    }
}
