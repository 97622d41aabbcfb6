//! Sampling tests of [`Environment`]: chi-square against the pdf (the shared `sampling::chi2`
//! harness), normalisation, pdf consistency, bounded weights and rotation.

use super::*;
use crate::env::cube::Face;
use crate::env::disk::{self, ClippedTexel};
use crate::error::Result;
use crate::sampling::chi2::{self, ChiSquareConfig, ChiSquareResult, SphereCap};
use crate::sampling::xorshift::XorShift64;
use glam::{Vec2, Vec3};
use std::f64::consts::PI;
use std::path::Path;

const ALL: [Mapping; 3] = [Mapping::LatLong, Mapping::Angular, Mapping::Cube];

/// The shared test generator, with the two draws these tests make.
struct Rng(XorShift64);
impl Rng {
    fn new(seed: u64) -> Self {
        Rng(XorShift64::new(seed))
    }
    fn next(&mut self) -> f64 {
        self.0.next_f64()
    }
    fn vec2(&mut self) -> Vec2 {
        Vec2::new(self.next() as f32, self.next() as f32).min(Vec2::splat(0.999_999_9))
    }
}

/// A typical size for each mapping at scale `k` (latlong 2k×k, angular k×k, cube 4k/3 × k).
fn size(m: Mapping, k: usize) -> (usize, usize) {
    match m {
        Mapping::LatLong => (2 * k, k),
        Mapping::Angular => (k, k),
        Mapping::Cube => (4 * (k / 3).max(1), 3 * (k / 3).max(1)),
    }
}

fn env(m: Mapping, (w, h): (usize, usize), texels: Vec<Rgb>) -> Environment {
    Environment::from_texels(w, h, texels, m, 1.0, 0.0).unwrap_or_else(|e| panic!("{m} {w}×{h}: {e}"))
}

fn constant(m: Mapping, wh: (usize, usize), c: Rgb) -> Environment {
    env(m, wh, vec![c; wh.0 * wh.1])
}

/// Black except texel (x, y).
fn single(m: Mapping, (w, h): (usize, usize), x: usize, y: usize) -> Environment {
    let mut t = vec![Rgb::ZERO; w * h];
    t[y * w + x] = Rgb::new(5.0, 3.0, 1.0);
    env(m, (w, h), t)
}

/// Random texels, some of them black.
fn random(m: Mapping, (w, h): (usize, usize), seed: u64) -> Environment {
    let mut r = Rng::new(seed);
    let t = (0..w * h)
        .map(|_| {
            let v = r.next();
            if v < 0.2 {
                Rgb::ZERO
            } else {
                Rgb::new(v as f32 * 4.0, r.next() as f32, 0.5)
            }
        })
        .collect();
    env(m, (w, h), t)
}

fn cfg(samples: usize, seed: u64) -> ChiSquareConfig {
    ChiSquareConfig { samples, seed, quadrature: 8, ..Default::default() }
}

/// Chi-square with bins aligned to the image: `nx × ny` equal cells of uv (texel-aligned when
/// they divide W and H). A sample's bin is that of its map-frame uv; a bin's expected mass is
/// ∫ pdf(d(uv)) |dω/d(uv)| duv by an m×m midpoint rule, so a texel's edges are never straddled.
fn uv_chi2(e: &Environment, (nx, ny): (usize, usize), m: usize, c: &ChiSquareConfig) -> ChiSquareResult {
    uv_chi2_of(e, Importance::Luminance, (nx, ny), m, c)
}

/// [`uv_chi2`] of the distribution of `imp`.
fn uv_chi2_of(
    e: &Environment,
    imp: Importance,
    (nx, ny): (usize, usize),
    m: usize,
    c: &ChiSquareConfig,
) -> ChiSquareResult {
    let map = e.mapping();
    let mut counts = vec![0.0; nx * ny];
    let mut unbinned = 0;
    let mut rng = Rng::new(c.seed | 1);
    let mut reason = None;
    for _ in 0..c.samples {
        match e.sample_from(imp, rng.vec2()) {
            None => unbinned += 1,
            Some(s) => {
                if !(s.dir.is_finite() && (s.dir.length() - 1.0).abs() < 1e-4) {
                    reason.get_or_insert(format!("bad direction {}", s.dir));
                    continue;
                }
                let (u, v) = map.dir_to_uv_f64(e.to_map * s.dir);
                let i = ((u * nx as f64) as usize).min(nx - 1);
                let j = ((v * ny as f64) as usize).min(ny - 1);
                counts[j * nx + i] += 1.0;
            }
        }
    }
    let mut expected = vec![0.0; nx * ny];
    let (w, h) = (e.width() as f64, e.height() as f64);
    let mass = |uv: Vec2| match map.uv_to_dir(uv) {
        Some(d) => e.pdf_of(imp, e.to_world * d) as f64 * map.jacobian(uv) as f64,
        None => 0.0,
    };
    for j in 0..ny {
        for i in 0..nx {
            let mut s = 0.0;
            for b in 0..m {
                for a in 0..m {
                    let (u0, v0) =
                        ((i as f64 + a as f64 / m as f64) / nx as f64, (j as f64 + b as f64 / m as f64) / ny as f64);
                    let (du, dv) = (1.0 / (m * nx) as f64, 1.0 / (m * ny) as f64);
                    let mid = Vec2::new((u0 + 0.5 * du) as f32, (v0 + 0.5 * dv) as f32);
                    if map != Mapping::Angular {
                        s += mass(mid) * du * dv;
                        continue;
                    }
                    // Probe cells cut by the rim: pdf·J is constant on a texel's part of the
                    // disk, so weigh one interior point by the cell's exact clipped area.
                    let r = w / 2.0;
                    let (x0, y0) = (u0 * w - r, v0 * h - r);
                    let (x1, y1) = (x0 + du * w, y0 + dv * h);
                    if disk::texel_inside(x0, x1, y0, y1, r) {
                        s += mass(mid) * du * dv;
                    } else if !disk::texel_outside(x0, x1, y0, y1, r) {
                        let cell = ClippedTexel::new(x0, x1, y0, y1, r);
                        if let Some((px, py)) = cell.sample(0.5, 0.5) {
                            let p = Vec2::new(((px + r) / w) as f32, ((py + r) / h) as f32);
                            s += mass(p) * cell.area() / (w * h);
                        }
                    }
                }
            }
            expected[j * nx + i] = s;
        }
    }
    chi2::test_counts(&counts, &expected, unbinned, reason, c)
}

fn sphere_chi2(e: &Environment, c: &ChiSquareConfig) -> ChiSquareResult {
    chi2::test(&SphereCap::FULL, |u| e.sample(Vec2::new(u.y, u.z)).map(|s| s.dir), |d| e.pdf(d), c)
}

#[test]
fn chi2_constant_maps_on_the_sphere() {
    // Constant maps: the pdf is smooth enough for the harness's own (φ, cos θ) binning.
    let maps = [
        constant(Mapping::LatLong, (256, 128), Rgb::ONE),
        constant(Mapping::LatLong, (2, 3), Rgb::ONE),
        constant(Mapping::LatLong, (3, 2), Rgb::new(1.0, 0.5, 0.25)),
        constant(Mapping::Angular, (128, 128), Rgb::ONE),
        constant(Mapping::Cube, (128, 96), Rgb::ONE),
        constant(Mapping::Cube, (4, 3), Rgb::ONE),
        Environment::uniform(Rgb::ONE),
    ];
    let n = maps.len();
    for (k, e) in maps.iter().enumerate() {
        let mut c = cfg(200_000, 11 + k as u64);
        c.num_tests = n;
        let r = sphere_chi2(e, &c);
        assert!(r.passed, "{} {}×{}: {r}", e.mapping(), e.width(), e.height());
        assert!((r.pdf_integral - 1.0).abs() < 2e-3, "{r}");
    }
}

#[test]
fn chi2_texel_aligned() {
    // Spiky maps: bins aligned with texels (2×2 per texel) test both the texel choice and the
    // density within the texel.
    let maps = [
        single(Mapping::LatLong, (16, 8), 3, 0),
        single(Mapping::LatLong, (16, 8), 15, 4),
        single(Mapping::Angular, (16, 16), 8, 8),
        single(Mapping::Angular, (16, 16), 0, 7),
        single(Mapping::Angular, (16, 16), 13, 2),
        single(Mapping::Cube, (16, 12), 4, 0),
        single(Mapping::Cube, (16, 12), 15, 7),
        constant(Mapping::LatLong, (2, 3), Rgb::ONE),
        constant(Mapping::Angular, (6, 6), Rgb::ONE),
        random(Mapping::LatLong, (12, 6), 3),
        random(Mapping::Angular, (10, 10), 4),
        random(Mapping::Cube, (8, 6), 5),
    ];
    let n = maps.len();
    for (k, e) in maps.iter().enumerate() {
        let mut c = cfg(100_000, 101 + k as u64);
        c.num_tests = n;
        let r = uv_chi2(e, (2 * e.width(), 2 * e.height()), 12, &c);
        assert!(r.passed, "{} {}×{}: {r}", e.mapping(), e.width(), e.height());
        assert!((r.pdf_integral - 1.0).abs() < 2e-3, "{r}");
    }
}

#[test]
fn pdf_integrates_to_one() {
    // ∫ pdf dω = ∫ pdf·J duv over the image, by a fine texel-aligned midpoint rule.
    for m in ALL {
        for e in [random(m, size(m, 12), 9), single(m, size(m, 12), 5, 5), constant(m, size(m, 24), Rgb::ONE)] {
            let (w, h) = (e.width(), e.height());
            let k = 16;
            let mut s = 0.0;
            for j in 0..h * k {
                for i in 0..w * k {
                    let uv = Vec2::new(
                        ((i as f64 + 0.5) / (w * k) as f64) as f32,
                        ((j as f64 + 0.5) / (h * k) as f64) as f32,
                    );
                    if let Some(d) = m.uv_to_dir(uv) {
                        s += e.pdf(d) as f64 * m.jacobian(uv) as f64;
                    }
                }
            }
            s /= (w * h * k * k) as f64;
            // The angular rim's clipped texels are integrated by a grid, so allow its error.
            let tol = if m == Mapping::Angular { 5e-3 } else { 1e-4 };
            assert!((s - 1.0).abs() < tol, "{m} {w}×{h}: ∫pdf = {s}");
        }
    }
}

#[test]
fn sample_pdf_matches_pdf_and_radiance() {
    for m in ALL {
        for e in [random(m, size(m, 24), 21), constant(m, size(m, 6), Rgb::ONE)] {
            let mut rng = Rng::new(77);
            let mut none = 0;
            for _ in 0..20_000 {
                let Some(s) = e.sample(rng.vec2()) else {
                    none += 1;
                    continue;
                };
                let p = e.pdf(s.dir);
                assert!(s.pdf > 0.0 && s.pdf.is_finite());
                assert!((p - s.pdf).abs() <= 1e-4 * s.pdf, "{m}: pdf {p} vs {}", s.pdf);
                assert_eq!(s.radiance, e.radiance(s.dir));
                assert!(luminance(s.radiance) > 0.0, "{m}: sampled a black texel");
            }
            assert!(none < 5, "{m}: {none} zero-weight samples");
        }
    }
}

#[test]
fn latlong_weights_equal_the_integral() {
    let c = Rgb::new(0.5, 1.0, 2.0);
    let scale = 3.0;
    for (w, h) in [(1, 1), (2, 3), (64, 32), (512, 256)] {
        let e = Environment::from_texels(w, h, vec![c; w * h], Mapping::LatLong, scale, 25.0)
            .unwrap_or_else(|e| panic!("{e}"));
        let integral = c * scale * 4.0 * std::f32::consts::PI;
        assert!((e.luminance_integral() as f32 - luminance(integral)).abs() < 1e-5 * luminance(integral));
        let mut rng = Rng::new(5);
        for _ in 0..20_000 {
            let s = e.sample(rng.vec2()).unwrap_or_else(|| panic!("{w}×{h}: no sample"));
            let wgt = s.radiance / s.pdf;
            assert!(
                (wgt - integral).abs().max_element() <= 2e-6 * integral.max_element(),
                "{w}×{h}: L/pdf = {wgt} vs {integral} at {}",
                s.dir
            );
        }
    }
    // Any lat-long map: Y(L)/pdf is the luminance integral for every sample, poles included.
    let e = random(Mapping::LatLong, (32, 16), 8);
    let sigma = e.luminance_integral();
    let mut rng = Rng::new(6);
    for _ in 0..20_000 {
        let Some(s) = e.sample(rng.vec2()) else {
            continue;
        };
        let r = luminance(s.radiance) as f64 / s.pdf as f64;
        assert!((r - sigma).abs() < 1e-5 * sigma, "{r} vs {sigma}");
    }
}

/// max over texels of (max J / mean J) within the texel's valid part: the mean from a 16×16
/// midpoint grid, the max from a grid that includes the texel's edges (J falls away from the
/// image centre and from a face's centre, so its maximum over a texel is on an edge or inside).
fn jacobian_spread(m: Mapping, w: usize, h: usize) -> f64 {
    let k = 16;
    let at = |x: usize, y: usize, a: f64, b: f64| {
        let uv = Vec2::new(((x as f64 + a) / w as f64) as f32, ((y as f64 + b) / h as f64) as f32);
        m.uv_to_dir(uv).map(|_| m.jacobian(uv) as f64)
    };
    let mut worst: f64 = 1.0;
    for y in 0..h {
        for x in 0..w {
            let (mut sum, mut n, mut max) = (0.0, 0, 0.0f64);
            for b in 0..k {
                for a in 0..k {
                    let f = |i: usize| (i as f64 + 0.5) / k as f64;
                    if let Some(j) = at(x, y, f(a), f(b)) {
                        sum += j;
                        n += 1;
                    }
                }
            }
            for b in 0..=k {
                for a in 0..=k {
                    // Just inside the edges, so that a point stays on this texel's cube face.
                    let f = |i: usize| (i as f64 / k as f64).clamp(1e-6, 1.0 - 1e-6);
                    if let Some(j) = at(x, y, f(a), f(b)) {
                        max = max.max(j);
                    }
                }
            }
            if n > 0 && sum > 0.0 {
                worst = worst.max(max / (sum / n as f64));
            }
        }
    }
    worst
}

#[test]
fn angular_and_cube_weights_are_bounded() {
    for m in [Mapping::Angular, Mapping::Cube] {
        for k in [6, 24, 96] {
            let (w, h) = size(m, k);
            let e = constant(m, (w, h), Rgb::ONE);
            // Y(L)/pdf = Σ·J(uv)/J̄(texel) ≤ Σ·spread, with Σ = 4π for a constant map of 1.
            let spread = jacobian_spread(m, w, h);
            let bound = 4.0 * PI * spread * 1.1;
            let mut rng = Rng::new(k as u64);
            let mut max_w: f64 = 0.0;
            for _ in 0..20_000 {
                let Some(s) = e.sample(rng.vec2()) else {
                    continue;
                };
                let wgt = luminance(s.radiance) as f64 / s.pdf as f64;
                assert!(wgt.is_finite() && wgt <= bound, "{m} {w}×{h}: weight {wgt} > {bound}");
                max_w = max_w.max(wgt);
            }
            if m == Mapping::Cube {
                // The cube's Jacobian barely varies inside a texel: weights stay near 4π.
                assert!(spread < 1.0 + 3.0 / (w / 4) as f64, "{spread}");
            }
            eprintln!("{m} {w}×{h}: J spread {spread:.4}, max L/pdf {max_w:.4} (4π = {:.4})", 4.0 * PI);
        }
    }
}

#[test]
fn rotation_turns_the_map_about_y() {
    let deg = 37.0f32;
    let turn = Mat3::from_rotation_y(-deg.to_radians());
    for m in ALL {
        let (w, h) = size(m, 12);
        let base = random(m, (w, h), 33);
        let texels = base.texels.iter().map(|t| t.radiance).collect();
        let rot = Environment::from_texels(w, h, texels, m, 1.0, deg).unwrap_or_else(|e| panic!("{e}"));
        let mut checked = 0;
        for y in 0..h {
            for x in 0..w {
                let uv = Vec2::new((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32);
                let Some(d) = m.uv_to_dir(uv) else {
                    continue;
                };
                assert_eq!(rot.radiance(turn * d), base.radiance(d), "{m} texel {x},{y}");
                let (p0, p1) = (base.pdf(d), rot.pdf(turn * d));
                assert!((p0 - p1).abs() <= 1e-4 * p0.max(1e-30), "{m}: {p0} vs {p1}");
                checked += 1;
            }
        }
        assert!(checked >= w * h / 2);
        // The map is not symmetric about Y, so the rotation must change what a direction sees.
        let differ = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .filter_map(|(x, y)| m.uv_to_dir(Vec2::new((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32)))
            .filter(|&d| rot.radiance(d) != base.radiance(d))
            .count();
        assert!(differ > 0, "{m}: rotation changed nothing");
        // Samples turn with the map.
        let mut rng = Rng::new(4);
        for _ in 0..200 {
            let u = rng.vec2();
            if let (Some(a), Some(b)) = (base.sample(u), rot.sample(u)) {
                assert!((turn * a.dir - b.dir).length() < 1e-4, "{m}: {} vs {}", turn * a.dir, b.dir);
            }
        }
    }
}

#[test]
fn black_and_uniform_environments() {
    for m in ALL {
        let e = constant(m, size(m, 6), Rgb::ZERO);
        assert!(!e.has_distribution());
        assert!(e.sample(Vec2::splat(0.3)).is_none());
        assert_eq!(e.pdf(Vec3::Y), 0.0);
        assert_eq!(e.luminance_integral(), 0.0);
    }
    let u = Environment::uniform(Rgb::ONE);
    assert!(u.has_distribution());
    assert_eq!((u.width(), u.height(), u.mapping()), (1, 1, Mapping::LatLong));
    let mut rng = Rng::new(3);
    for _ in 0..1000 {
        let s = u.sample(rng.vec2()).unwrap_or_else(|| panic!("no sample"));
        assert_eq!(s.radiance, Rgb::ONE);
        assert!((s.pdf - 1.0 / (4.0 * std::f32::consts::PI)).abs() < 1e-7);
        assert!((s.dir.length() - 1.0).abs() < 1e-5);
        // The one-texel shortcut of the look-ups agrees with the pdf computed from the
        // distribution, and with the sample's.
        let d = s.dir * -1.0;
        assert_eq!(u.radiance_pdf(d), (Rgb::ONE, u.pdf_in_map_frame(Importance::Luminance, d, 0, 0)));
        assert_eq!(u.radiance_pdf(d).1, s.pdf);
    }
    assert_eq!(u.radiance(Vec3::new(0.3, -0.2, 0.9).normalize()), Rgb::ONE);
    assert!(!Environment::uniform(Rgb::ZERO).has_distribution());
    assert_eq!(Environment::uniform(Rgb::ZERO).radiance_pdf(Vec3::Y), (Rgb::ZERO, 0.0));
    assert_eq!(Environment::uniform(Rgb::new(f32::NAN, -1.0, 2.0)).radiance(Vec3::X), Rgb::new(0.0, 0.0, 2.0));
}

#[test]
fn shapes_and_arguments_are_checked() {
    let msg = |r: Result<Environment>| r.err().map(|e| e.to_string()).unwrap_or_default();
    let t = |n: usize| vec![Rgb::ONE; n];
    let cube = msg(Environment::from_texels(8, 5, t(40), Mapping::Cube, 1.0, 0.0));
    assert!(cube.contains("8×5") && cube.contains("4:3"), "{cube}");
    let ang = msg(Environment::from_texels(8, 4, t(32), Mapping::Angular, 1.0, 0.0));
    assert!(ang.contains("8×4") && ang.contains("square"), "{ang}");
    assert!(msg(Environment::from_texels(0, 0, t(0), Mapping::LatLong, 1.0, 0.0)).contains("0×0"));
    assert!(msg(Environment::from_texels(2, 2, t(3), Mapping::LatLong, 1.0, 0.0)).contains("3 texels"));
    assert!(msg(Environment::from_texels(2, 1, t(2), Mapping::LatLong, -1.0, 0.0)).contains("scale"));
    assert!(msg(Environment::from_texels(2, 1, t(2), Mapping::LatLong, 1.0, f32::NAN)).contains("rotation"));
    let mut bad = t(2);
    bad[1].y = f32::NAN;
    assert!(msg(Environment::from_texels(2, 1, bad, Mapping::LatLong, 1.0, 0.0)).contains("1 of 2 texels"));
    for m in ALL {
        let e = constant(m, size(m, 6), Rgb::ONE);
        assert!(e.memory_bytes() >= e.width() * e.height() * 12);
    }
}

#[test]
fn cube_and_angular_outside_texels_have_no_weight() {
    let e = constant(Mapping::Cube, (8, 6), Rgb::ONE);
    let dist = e.dist.as_ref().unwrap_or_else(|| panic!("no distribution"));
    for (x, y) in [(0, 0), (7, 0), (6, 5), (0, 5), (4, 1), (2, 0), (3, 3), (7, 2)] {
        let expect_zero = Face::at_cell(x / 2, y / 2).is_none();
        assert_eq!(dist.pmf(x, y) == 0.0, expect_zero, "texel {x},{y}");
    }
    let e = constant(Mapping::Angular, (8, 8), Rgb::ONE);
    let dist = e.dist.as_ref().unwrap_or_else(|| panic!("no distribution"));
    assert_eq!(dist.pmf(0, 0), 0.0);
    assert!(dist.pmf(0, 3) > 0.0 && dist.pmf(3, 3) > dist.pmf(0, 3));
}

#[test]
fn one_lookup_gives_the_radiance_and_pdf_of_separate_lookups() {
    // The latlong pdf stored beside each texel must be the one computed from the distribution.
    for m in ALL {
        let (w, h) = size(m, 10);
        let e = random(m, (w, h), 7);
        let mut checked = 0;
        for y in 0..h {
            for x in 0..w {
                let uv = Vec2::new((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32);
                let Some(d) = m.uv_to_dir(uv) else { continue };
                let (tx, ty) = m.texel(d, w, h);
                let (l, pdf) = e.radiance_pdf(d);
                assert_eq!(l, e.radiance(d));
                assert_eq!(
                    pdf.to_bits(),
                    e.pdf_in_map_frame(Importance::Luminance, d, tx, ty).to_bits(),
                    "{m} ({x}, {y})"
                );
                checked += (pdf > 0.0) as usize;
            }
        }
        assert!(checked > w * h / 3, "{m}: {checked}");
    }
}

/// Random maps in every mapping, and ones whose bright texels sit on a dim constant sky.
fn compensated_maps() -> Vec<Environment> {
    let mut maps: Vec<Environment> = ALL.iter().map(|&m| random(m, size(m, 12), 31)).collect();
    for m in ALL {
        let (w, h) = size(m, 12);
        let mut t = vec![Rgb::splat(0.5); w * h];
        t[(h / 3) * w + w / 2] = Rgb::splat(400.0);
        t[(h / 2) * w + w / 4] = Rgb::splat(40.0);
        maps.push(env(m, (w, h), t));
    }
    maps
}

#[test]
fn compensated_chi2_texel_aligned() {
    let maps = compensated_maps();
    let n = maps.len();
    for (k, e) in maps.iter().enumerate() {
        assert!(e.has(Importance::Compensated), "{}", e.mapping());
        let mut c = cfg(100_000, 301 + k as u64);
        c.num_tests = n;
        let r = uv_chi2_of(e, Importance::Compensated, (2 * e.width(), 2 * e.height()), 12, &c);
        assert!(r.passed, "{} {}×{}: {r}", e.mapping(), e.width(), e.height());
        assert!((r.pdf_integral - 1.0).abs() < 2e-3, "{r}");
    }
}

#[test]
fn compensated_pdf_is_the_luminance_above_the_mean() {
    // P(texel) ∝ max(0, Y − Ȳ)·Ω, Ȳ = ΣYΩ/ΣΩ: zero at or below the mean; and a sample's pdf and
    // radiance are those of a look-up of its direction.
    for e in compensated_maps() {
        let m = e.mapping();
        let lum = e.texel_luminances();
        let mean = e.mean_luminance(&lum);
        let (w, h) = (e.width(), e.height());
        let mut norm = 0.0;
        for y in 0..h {
            for x in 0..w {
                norm += (lum[y * w + x] - mean).max(0.0) * e.layout.texel_solid_angle(x, y);
            }
        }
        let mut checked = 0;
        for y in 0..h {
            for x in 0..w {
                let Some(d) = e.layout.point_in_texel(x, y, Vec2::splat(0.5)) else {
                    continue;
                };
                // Layout::pdf is linear in the texel's probability: divide it out.
                let p_texel = e.pdf_of(Importance::Compensated, e.to_world * d) as f64 / e.layout.pdf(1.0, d, x, y);
                let want = (lum[y * w + x] - mean).max(0.0) * e.layout.texel_solid_angle(x, y) / norm;
                assert!((p_texel - want).abs() <= 1e-5 * want + 1e-12, "{m} ({x},{y}): P {p_texel} vs {want}");
                checked += 1;
            }
        }
        assert!(checked >= w * h / 2, "{m}: {checked} texels checked");
        let mut rng = Rng::new(5);
        for _ in 0..5000 {
            let s = e.sample_from(Importance::Compensated, rng.vec2()).expect("a sample");
            let (l, p) = e.radiance_pdf_of(Importance::Compensated, s.dir);
            assert_eq!((l, p.to_bits()), (s.radiance, s.pdf.to_bits()), "{m}");
            assert!(luminance(s.radiance) as f64 > mean, "{m}: sampled a texel at or below the mean");
        }
    }
}

#[test]
fn many_samples_at_once_equal_one_at_a_time() {
    let mut maps = compensated_maps();
    maps.extend(compensated_maps().into_iter().map(bilinear));
    maps.push(sun_map((64, 32), 0.3));
    for e in maps {
        let mut rng = Rng::new(8);
        let u: Vec<Vec2> = (0..3000).map(|_| rng.vec2()).collect();
        for imp in [Importance::Luminance, Importance::Compensated] {
            let (mut draws, mut out) = (Draws::default(), Vec::new());
            e.sample_many(imp, &u, None, &mut draws, &mut out);
            assert_eq!(out.len(), u.len());
            for (u, s) in u.iter().zip(&out) {
                assert_eq!(*s, e.sample_from(imp, *u), "{} {imp:?}", e.mapping());
            }
            // With a normal per sample (some zero, some NaN): the same samples, but None where
            // the direction is below the normal, and only there.
            let normals: Vec<Vec3> = (0..u.len())
                .map(|i| match i % 50 {
                    0 => Vec3::ZERO,
                    1 => Vec3::NAN,
                    _ => crate::sampling::warp::square_to_uniform_sphere(rng.vec2()),
                })
                .collect();
            e.sample_many(imp, &u, Some(&normals), &mut draws, &mut out);
            let mut culled = 0;
            for ((u, s), n) in u.iter().zip(&out).zip(&normals) {
                let one = e.sample_from(imp, *u);
                let below = one.is_some_and(|o| o.dir.dot(*n) <= 0.0);
                culled += below as usize;
                assert_eq!(*s, one.filter(|_| !below), "{} {imp:?} n = {n}", e.mapping());
            }
            assert!(culled > u.len() / 4, "{}: only {culled} of {} culled", e.mapping(), u.len());
        }
    }
}

#[test]
fn many_lookups_at_once_equal_one_at_a_time() {
    // Both importances' pdfs (one beside the radiance, one in an array of its own) and both
    // filters: bit for bit those of one direction at a time.
    let mut rng = Rng::new(9);
    let dirs: Vec<Vec3> = (0..3000).map(|_| crate::sampling::warp::square_to_uniform_sphere(rng.vec2())).collect();
    let mut maps = compensated_maps();
    maps.extend(compensated_maps().into_iter().map(bilinear));
    maps.push(Environment::uniform(Rgb::new(0.2, 0.4, 0.8)));
    for e in maps {
        let what = format!("{} {:?}", e.mapping(), e.filter());
        let (mut scratch, mut out) = (Lookups::default(), Vec::new());
        for imp in [Some(Importance::Luminance), Some(Importance::Compensated), None] {
            e.radiance_pdf_many(imp, &dirs, &mut scratch, &mut out);
            assert_eq!(out.len(), dirs.len());
            for (&d, &(l, p)) in dirs.iter().zip(&out) {
                // Without an importance, only the radiance is asked for.
                let (l1, p1) = imp.map_or((e.radiance(d), 0.0), |imp| e.radiance_pdf_of(imp, d));
                assert_eq!((l, p.to_bits()), (l1, p1.to_bits()), "{what} {imp:?} {d}");
            }
        }
    }
}

#[test]
fn a_constant_map_has_no_compensated_distribution() {
    for m in ALL {
        let e = constant(m, size(m, 12), Rgb::new(0.3, 0.6, 0.9));
        assert!(e.has_distribution() && !e.has(Importance::Compensated), "{m}");
        assert!(e.sample_from(Importance::Compensated, Vec2::splat(0.4)).is_none());
        assert_eq!(e.pdf_of(Importance::Compensated, Vec3::Y), 0.0);
        assert_eq!(e.radiance_pdf_of(Importance::Compensated, Vec3::X).1, 0.0);
    }
    let u = Environment::uniform(Rgb::ONE);
    assert!(u.has_distribution() && !u.has(Importance::Compensated));
    assert_eq!(u.radiance_pdf_of(Importance::Compensated, Vec3::Z), (Rgb::ONE, 0.0));
}

// ---- `--env-filter bilinear`: look-ups, and distributions that cover what they read ----

/// `e` read bilinearly (its distributions rebuilt for that).
fn bilinear(e: Environment) -> Environment {
    e.with_filter(Filter::Bilinear).unwrap_or_else(|err| panic!("{err}"))
}

/// Maps whose light is a few isolated bright texels on black, in every mapping: the case where
/// plain texel weights would miss the bilinear halo around each bright texel.
fn spiky_maps() -> Vec<Environment> {
    let mut maps = Vec::new();
    for m in ALL {
        let (w, h) = size(m, 12);
        let mut t = vec![Rgb::ZERO; w * h];
        let mut lit = 0;
        for (k, &(x, y)) in [(w / 2, h / 3), (w / 4 + 1, h / 2), (w - 1, h / 2 + 1), (w / 3, 0)].iter().enumerate() {
            // The angular corners and the cube's empty cells are never read: light only what is.
            let omega = Layout::new(m, w, h).texel_solid_angle(x, y);
            if omega > 0.0 {
                t[y * w + x] = Rgb::new(20.0, 10.0, 5.0) * (k + 1) as f32;
                lit += 1;
            }
        }
        assert!(lit >= 2, "{m}: {lit} lit texels");
        maps.push(bilinear(env(m, (w, h), t)));
    }
    maps
}

#[test]
fn bilinear_chi2_pdf_and_samples() {
    // The distributions sampled under bilinear look-ups (mean-of-bilinear texel weights): chi-square
    // against their pdf, the pdf integrates to 1, and a sample's pdf and radiance are those of a
    // look-up of its direction.
    let mut maps = spiky_maps();
    for m in ALL {
        maps.push(bilinear(random(m, size(m, 12), 41)));
        maps.push(bilinear(single(m, size(m, 12), 5, 5)));
    }
    maps.push(sun_map((24, 12), 0.5));
    let n = maps.len();
    for (k, e) in maps.iter().enumerate() {
        let m = e.mapping();
        for imp in [Importance::Luminance, Importance::Compensated] {
            if !e.has(imp) {
                continue;
            }
            let mut c = cfg(100_000, 501 + k as u64);
            c.num_tests = 2 * n;
            let r = uv_chi2_of(e, imp, (2 * e.width(), 2 * e.height()), 12, &c);
            assert!(r.passed, "{m} {}×{} {imp:?}: {r}", e.width(), e.height());
            assert!((r.pdf_integral - 1.0).abs() < 2e-3, "{r}");
            let mut rng = Rng::new(13 + k as u64);
            for _ in 0..5000 {
                let Some(s) = e.sample_from(imp, rng.vec2()) else { continue };
                let (l, p) = e.radiance_pdf_of(imp, s.dir);
                assert_eq!((l, p.to_bits()), (s.radiance, s.pdf.to_bits()), "{m} {imp:?}");
                assert_eq!(l, e.radiance(s.dir));
            }
        }
    }
}

/// A `w`×`h` lat-long sky read bilinearly: a smooth gradient, and a hard-edged sun of angular
/// radius `radius` at mid latitude 500× brighter, the case where texels beside a bright edge
/// read much more light near it than at their far side.
fn sun_map((w, h): (usize, usize), radius: f32) -> Environment {
    let sun = latlong::uv_to_dir(Vec2::new(0.3, 0.4));
    let t = (0..w * h)
        .map(|i| {
            let d = latlong::uv_to_dir(Vec2::new(((i % w) as f32 + 0.5) / w as f32, ((i / w) as f32 + 0.5) / h as f32));
            let sky = Rgb::new(0.6, 0.8, 1.0) * (1.0 + 0.5 * d.y);
            if d.dot(sun) > radius.cos() {
                Rgb::splat(500.0)
            } else {
                sky
            }
        })
        .collect();
    bilinear(env(Mapping::LatLong, (w, h), t))
}

#[test]
fn bilinear_light_samples_carry_the_luminance_integral() {
    // Light samples placed in proportion to the bilinear luminance inside their texel have
    // Y(L)/pdf = Σ Y·Ω up to the texel's flatness (within 25 % where it is not placed) and θ's
    // curvature across a row (where it is): as under `nearest`, no sample outweighs another.
    let e = sun_map((64, 32), 0.3);
    let z = e.luminance_integral();
    let mut rng = Rng::new(21);
    let (mut lo, mut hi, mut n) = (f64::MAX, 0.0f64, 0);
    for _ in 0..50_000 {
        let Some(s) = e.sample(rng.vec2()) else { continue };
        let r = luminance(s.radiance) as f64 / s.pdf as f64 / z;
        (lo, hi, n) = (lo.min(r), hi.max(r), n + 1);
    }
    assert!(n > 49_000 && lo > 0.75 && hi < 1.3, "{n} samples, Y/pdf from {lo} to {hi} of the integral");
    // Teeth: placed uniformly in its texel (pdf P/Ω), a sample beside the sun's edge would
    // weigh several times the integral.
    let (w, h) = (e.width(), e.height());
    let mut worst = 0.0f64;
    for j in 0..h * 8 {
        for i in 0..w * 8 {
            let d = latlong::uv_to_dir(Vec2::new((i as f32 + 0.5) / (w * 8) as f32, (j as f32 + 0.5) / (h * 8) as f32));
            let (x, y) = latlong::texel(d, w, h);
            let uniform = e.pdf_in_map_frame(Importance::Luminance, d, x, y) as f64;
            worst = worst.max(luminance(e.radiance(d)) as f64 / uniform / z);
        }
    }
    assert!(worst > 3.0, "uniform placement would weigh at most {worst} of the integral: no edge to test");
}

#[test]
fn bilinear_support_covers_every_lit_direction() {
    // Every direction with bilinear radiance > 0 has pdf > 0 (else `env` would be biased): a
    // fine grid over each map, sub-texel, so the halo beside each bright texel is visited.
    for e in spiky_maps() {
        let (m, w, h) = (e.mapping(), e.width(), e.height());
        let k = 8;
        let (mut lit, mut halo) = (0, 0);
        for j in 0..h * k {
            for i in 0..w * k {
                let uv = Vec2::new((i as f32 + 0.5) / (w * k) as f32, (j as f32 + 0.5) / (h * k) as f32);
                let Some(d) = m.uv_to_dir(uv) else { continue };
                let (l, p) = e.radiance_pdf(d);
                if luminance(l) > 0.0 {
                    lit += 1;
                    assert!(p > 0.0, "{m} at {uv}: radiance {l} but pdf 0");
                    let (x, y) = m.texel(d, w, h);
                    halo += (luminance(e.texels[y * w + x].radiance) == 0.0) as usize;
                }
            }
        }
        // The test has teeth: some lit directions lie in black texels.
        assert!(halo > 0 && lit > halo, "{m}: {lit} lit, {halo} in black texels");
    }
}

/// Estimates of ∫ Y(L(ω)) dω with their standard errors: by `e`'s own luminance distribution
/// (Y(L)/pdf) and, independently of it, by uniform sampling of the sphere (4π·Y(L)).
fn estimates(e: &Environment, n: usize, seed: u64) -> ((f64, f64), (f64, f64)) {
    let mean_se = |xs: &[f64]| {
        let m = xs.iter().sum::<f64>() / xs.len() as f64;
        let v = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (xs.len() - 1) as f64;
        (m, (v / xs.len() as f64).sqrt())
    };
    let mut rng = Rng::new(seed);
    let by_env: Vec<f64> =
        (0..n).map(|_| e.sample(rng.vec2()).map_or(0.0, |s| luminance(s.radiance) as f64 / s.pdf as f64)).collect();
    let uniform: Vec<f64> = (0..n)
        .map(|_| {
            let (z, phi) = (1.0 - 2.0 * rng.next(), 2.0 * PI * rng.next());
            let r = (1.0 - z * z).max(0.0).sqrt();
            let d = Vec3::new((r * phi.cos()) as f32, z as f32, (r * phi.sin()) as f32);
            4.0 * PI * luminance(e.radiance(d)) as f64
        })
        .collect();
    (mean_se(&by_env), mean_se(&uniform))
}

#[test]
fn env_sampling_is_unbiased_under_bilinear_lookups() {
    // E[Y/pdf] over the map's own distribution equals ∫ Y dω (estimated by uniform sampling of
    // the sphere, which never looks at the distribution) within standard errors. The same
    // look-ups with the nearest-texel distribution (plain texel weights) miss the halo beside
    // each bright texel, 7/16 of its light: that variant must fail by many standard errors.
    for (k, e) in spiky_maps().into_iter().enumerate() {
        let m = e.mapping();
        let ((got, se_got), (want, se_want)) = estimates(&e, 400_000, 900 + k as u64);
        let se = (se_got * se_got + se_want * se_want).sqrt();
        assert!(se < 0.02 * want, "{m}: standard error {se} of {want} too large to decide");
        assert!((got - want).abs() <= 4.0 * se, "{m}: env {got} ± {se_got} vs uniform {want} ± {se_want}");
        let mut plain = e.clone().with_filter(Filter::Nearest).unwrap_or_else(|err| panic!("{err}"));
        plain.filter = Filter::Bilinear;
        let ((biased, se_b), _) = estimates(&plain, 400_000, 900 + k as u64);
        let se = (se_b * se_b + se_want * se_want).sqrt();
        assert!(
            (biased - want).abs() > 10.0 * se,
            "{m}: plain weights {biased} vs {want}: no bias seen (test has no teeth)"
        );
    }
}

#[test]
fn nearest_keeps_todays_distribution() {
    // `nearest` is the piecewise-constant map: its texel weights are the texels' own luminances,
    // bit for bit whatever filter the map was built with first.
    for m in ALL {
        let e = random(m, size(m, 12), 17);
        let round_trip = bilinear(e.clone()).with_filter(Filter::Nearest).unwrap_or_else(|err| panic!("{err}"));
        assert_eq!(e.filter(), Filter::Nearest);
        let lum: Vec<f64> = e.texels.iter().map(|t| luminance(t.radiance) as f64).collect();
        assert_eq!(e.texel_luminances(), lum);
        let mut rng = Rng::new(3);
        for _ in 0..2000 {
            let u = rng.vec2();
            assert_eq!(e.sample(u), round_trip.sample(u), "{m}");
            assert_eq!(e.sample_from(Importance::Compensated, u), round_trip.sample_from(Importance::Compensated, u));
        }
        // Bilinear weights differ (they spread each texel over its neighbours).
        assert_ne!(bilinear(e.clone()).texel_luminances(), lum, "{m}");
    }
}

/// An independent bilinear look-up of a `w`×`h` lat-long map at unit direction `d`, straight
/// from SPEC: u = atan2(x, −z)/2π, v = acos(y)/π, texel centres at ((i+½)/W, (j+½)/H),
/// periodic in u, rows clamped.
fn latlong_bilinear_reference(texels: &[Rgb], w: usize, h: usize, d: Vec3) -> Rgb {
    let (x, y, z) = (d.x as f64, d.y as f64, d.z as f64);
    let u = x.atan2(-z).rem_euclid(2.0 * PI) / (2.0 * PI);
    let v = y.clamp(-1.0, 1.0).acos() / PI;
    let (px, py) = (u * w as f64 - 0.5, v * h as f64 - 0.5);
    let (i0, j0) = (px.floor(), py.floor());
    let (tx, ty) = ((px - i0) as f32, (py - j0) as f32);
    let at = |i: f64, j: f64| {
        let i = (i as i64).rem_euclid(w as i64) as usize;
        let j = (j as i64).clamp(0, h as i64 - 1) as usize;
        texels[j * w + i]
    };
    (at(i0, j0) * (1.0 - tx) + at(i0 + 1.0, j0) * tx) * (1.0 - ty)
        + (at(i0, j0 + 1.0) * (1.0 - tx) + at(i0 + 1.0, j0 + 1.0) * tx) * ty
}

#[test]
fn latlong_bilinear_matches_an_independent_interpolation() {
    let (w, h) = (4, 2);
    let t: Vec<Rgb> = (0..w * h).map(|i| Rgb::new(i as f32, (i * i) as f32 * 0.5, 7.0 - i as f32)).collect();
    let e = bilinear(env(Mapping::LatLong, (w, h), t.clone()));
    let mut rng = Rng::new(23);
    let mut seam = 0;
    for k in 0..20_000 {
        let d = if k < 200 {
            // Near the seam (−Z, u = 0) and the poles.
            let a = (rng.next() - 0.5) * 0.4;
            let y = if k < 100 { rng.next() * 2.0 - 1.0 } else { 0.999 * (rng.next() * 2.0 - 1.0).signum() };
            let r = (1.0f64 - y * y).sqrt();
            Vec3::new((r * a.sin()) as f32, y as f32, (-r * a.cos()) as f32)
        } else {
            let (z, phi) = (1.0 - 2.0 * rng.next(), 2.0 * PI * rng.next());
            let r = (1.0 - z * z).max(0.0).sqrt();
            Vec3::new((r * phi.cos()) as f32, z as f32, (r * phi.sin()) as f32)
        };
        let got = e.radiance(d);
        let want = latlong_bilinear_reference(&t, w, h, d);
        assert!((got - want).abs().max_element() < 2e-4 * 20.0, "{d}: {got} vs {want}");
        seam += (d.z < 0.0 && d.x.abs() < 0.1 * d.z.abs()) as usize;
    }
    assert!(seam > 50);
    // Exactly at texel centres the look-up is the texel.
    for j in 0..h {
        for i in 0..w {
            let d = latlong::uv_to_dir(Vec2::new((i as f32 + 0.5) / w as f32, (j as f32 + 0.5) / h as f32));
            assert!((e.radiance(d) - t[j * w + i]).abs().max_element() < 1e-3, "({i},{j})");
        }
    }
}

#[test]
fn cube_bilinear_is_continuous_across_face_edges_and_corners() {
    // Two directions a hair apart on either side of a face edge (or at a corner) read nearly the
    // same radiance: bilinear look-ups reach across the edge to the adjacent face's texels.
    let (w, h) = (12, 9);
    let mut rng = Rng::new(29);
    let t: Vec<Rgb> = (0..w * h).map(|_| Rgb::new(rng.next() as f32, rng.next() as f32, 1.0)).collect();
    let e = bilinear(env(Mapping::Cube, (w, h), t));
    let near = bilinear(env(Mapping::Cube, (w, h), vec![Rgb::ONE; w * h]));
    let mut crossed = 0;
    for _ in 0..20_000 {
        // A random point on a random cube edge or corner, nudged both ways.
        let mut p = [rng.next() * 2.0 - 1.0, 1.0, 1.0];
        if rng.next() < 0.1 {
            p[0] = 1.0;
        }
        for c in p.iter_mut() {
            if rng.next() < 0.5 {
                *c = -*c;
            }
        }
        let k = (rng.next() * 3.0) as usize % 3;
        p.rotate_left(k);
        let d = Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32).normalize();
        let tangent = d.any_orthonormal_vector();
        let (a, b) = ((d + tangent * 1e-4).normalize(), (d - tangent * 1e-4).normalize());
        let (fa, fb) = (cube::face_of(a).0, cube::face_of(b).0);
        crossed += (fa != fb) as usize;
        let (la, lb) = (e.radiance(a), e.radiance(b));
        assert!((la - lb).abs().max_element() < 2e-3, "{d}: {la} vs {lb} ({fa:?}/{fb:?})");
        // Renormalised weights: a constant map stays constant at edges and corners.
        assert!((near.radiance(a) - Rgb::ONE).abs().max_element() < 1e-5);
    }
    assert!(crossed > 5000, "{crossed} crossings");
}

#[test]
fn angular_bilinear_never_reads_outside_the_disk() {
    // Texels wholly outside the disk hold a huge value: no look-up may see it, and the rim stays
    // a convex mix of the texels inside.
    let n = 8;
    let layout = Layout::new(Mapping::Angular, n, n);
    let t: Vec<Rgb> = (0..n * n)
        .map(|i| {
            if layout.texel_solid_angle(i % n, i / n) > 0.0 {
                Rgb::splat(1.0 + (i % 3) as f32)
            } else {
                Rgb::splat(1e6)
            }
        })
        .collect();
    let e = bilinear(env(Mapping::Angular, (n, n), t));
    let mut rng = Rng::new(31);
    for _ in 0..50_000 {
        let (z, phi) = (1.0 - 2.0 * rng.next(), 2.0 * PI * rng.next());
        let r = (1.0 - z * z).max(0.0).sqrt();
        let d = Vec3::new((r * phi.cos()) as f32, (r * phi.sin()) as f32, z as f32);
        let l = e.radiance(d);
        assert!(l.max_element() <= 3.0 + 1e-4 && l.min_element() >= 1.0 - 1e-4, "{d}: {l}");
    }
    assert!(e.radiance(Vec3::NEG_Z).max_element() <= 3.0 + 1e-4);
}

/// Measures (by hand) what the mean-of-bilinear texel weights gain over plain texel weights for
/// `env` light samples under bilinear look-ups of real maps (where no texel is black, so plain
/// weights are unbiased too): the variance per sample of Y(L)·max(0, n·ω)/π / pdf, averaged over
/// 32 normals. Both distributions cost the same per sample, so the ratio of variances is the
/// ratio of times to a given error.
/// Run: `cargo test --release --features obvhs --lib measure_bilinear_weights -- --ignored --nocapture`
#[test]
#[ignore]
fn measure_bilinear_weights() {
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/assets/hdri"));
    for name in ["blender_studio_1k.hdr", "venice_sunset_1k.hdr", "quarry_01_1k.hdr"] {
        let path = dir.join(name);
        if !path.exists() {
            eprintln!("skipped: {} is absent", path.display());
            continue;
        }
        let (mean, _) = Environment::load_filtered(&path, Mapping::LatLong, 1.0, 0.0, false, Filter::Bilinear)
            .unwrap_or_else(|e| panic!("{e}"));
        let mut plain = mean.clone().with_filter(Filter::Nearest).unwrap_or_else(|e| panic!("{e}"));
        plain.filter = Filter::Bilinear;
        let normals: Vec<Vec3> = (0..32)
            .map(|i| {
                let z = 1.0 - 2.0 * (i as f64 + 0.5) / 32.0;
                let (r, p) = ((1.0 - z * z).sqrt(), i as f64 * PI * (3.0 - 5f64.sqrt()));
                Vec3::new((r * p.cos()) as f32, z as f32, (r * p.sin()) as f32)
            })
            .collect();
        let stats = |e: &Environment| {
            let (mut var, mut means) = (0.0, Vec::new());
            for (k, n) in normals.iter().enumerate() {
                let mut rng = Rng::new(1000 + k as u64);
                let xs: Vec<f64> = (0..200_000)
                    .map(|_| {
                        e.sample(rng.vec2()).map_or(0.0, |s| {
                            luminance(s.radiance) as f64 * n.dot(s.dir).max(0.0) as f64 / PI / s.pdf as f64
                        })
                    })
                    .collect();
                let m = xs.iter().sum::<f64>() / xs.len() as f64;
                var += xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (xs.len() - 1) as f64 / (m * m);
                means.push(m);
            }
            (var / normals.len() as f64, means)
        };
        let ((v_mean, m_mean), (v_plain, m_plain)) = (stats(&mean), stats(&plain));
        let bias = m_mean.iter().zip(&m_plain).map(|(a, b)| ((b - a) / a).abs()).fold(0.0, f64::max);
        eprintln!(
            "{name}: relative variance per sample: mean-of-bilinear weights {v_mean:.4}, plain texel weights {v_plain:.4} (ratio plain/mean {:.3}); largest relative difference of the estimates {bias:.2e}",
            v_plain / v_mean
        );
    }
}
