//! Chi-square goodness-of-fit of every warp and distribution, pdf normalisation, and negative
//! controls that the harness must reject.

use embrace::sampling::chi2::{self, ChiSquareConfig, Discrete, Interval, SphereCap, Square};
use embrace::sampling::study::{AliasTable, FlatDistribution2D, PiecewiseConstant1D};
use embrace::sampling::warp::*;
use embrace::sampling::{Distribution1D, Distribution2D, ONE_MINUS_EPSILON};
use glam::{Vec2, Vec3};

/// The family of chi-square tests in this file, for the Šidák correction.
const NUM_TESTS: usize = 32;

fn cfg(seed: u64) -> ChiSquareConfig {
    ChiSquareConfig { seed, num_tests: NUM_TESTS, ..Default::default() }
}

fn uv(u: Vec3) -> Vec2 {
    Vec2::new(u.y, u.z)
}

/// A cap around +Z holding all but e⁻⁴ ≈ 1.8 % of a cos^n lobe's mass:
/// P(1 − cos α > t) = (1 − t)^(n+1) ≈ e^{−(n+1)t}.
fn lobe_cap(n: f32) -> SphereCap {
    SphereCap { pole: Vec3::Z, max_one_minus_cos: (4.0 / (n as f64 + 1.0)).min(2.0) }
}

#[test]
fn uniform_sphere_fits() {
    let r = chi2::test(&SphereCap::FULL, |u| Some(square_to_uniform_sphere(uv(u))), |_| uniform_sphere_pdf(), &cfg(1));
    assert!(r.passed, "{r}");
}

#[test]
fn uniform_hemisphere_fits() {
    let r =
        chi2::test(&SphereCap::FULL, |u| Some(square_to_uniform_hemisphere(uv(u))), uniform_hemisphere_pdf, &cfg(2));
    assert!(r.passed, "{r}");
}

#[test]
fn cosine_hemisphere_fits() {
    let r = chi2::test(&SphereCap::FULL, |u| Some(square_to_cosine_hemisphere(uv(u))), cosine_hemisphere_pdf, &cfg(3));
    assert!(r.passed, "{r}");
}

#[test]
fn cos_lobe_fits_on_the_sphere_for_small_exponents() {
    for (k, n) in [0.0f32, 1.0, 5.0].into_iter().enumerate() {
        let r = chi2::test(
            &SphereCap::FULL,
            |u| Some(square_to_cos_lobe(uv(u), n)),
            |v| cos_lobe_pdf(v, n),
            &cfg(10 + k as u64),
        );
        assert!(r.passed, "n = {n}: {r}");
    }
}

#[test]
fn cos_lobe_fits_in_a_zoomed_cap_for_large_exponents() {
    for (k, n) in [10.0f32, 100.0, 1e4, 1e6].into_iter().enumerate() {
        let r = chi2::test(
            &lobe_cap(n),
            |u| Some(square_to_cos_lobe(uv(u), n)),
            |v| cos_lobe_pdf(v, n),
            &cfg(20 + k as u64),
        );
        assert!(r.passed, "n = {n}: {r}");
        // The cap leaves (1 − t)^(n+1) ≈ e^-4 of the mass outside: those samples must be there.
        let outside = r.unbinned as f64 / r.samples as f64;
        let want = (1.0 - lobe_cap(n).max_one_minus_cos).powf(n as f64 + 1.0);
        assert!((outside - want).abs() < 5.0 * (want / r.samples as f64).sqrt(), "n = {n}: {outside} vs {want}");
    }
}

#[test]
fn lobe_around_a_rotated_axis_fits() {
    // What a BSDF does: the lobe about a mirror direction R, possibly below the horizon.
    let r_dir = Vec3::new(0.6, -0.3, 0.2).normalize();
    let frame = Frame::from_z(r_dir);
    let n = 30.0;
    let res = chi2::test(
        &SphereCap { pole: r_dir, max_one_minus_cos: 0.2 },
        |u| Some(frame.to_world(square_to_cos_lobe(uv(u), n))),
        |v| cos_lobe_pdf(frame.to_local(v), n),
        &cfg(30),
    );
    assert!(res.passed, "{res}");
}

#[test]
fn mixture_with_zero_weight_samples_fits() {
    // A Phong-like mixture about a tilted R whose lobe dips below the horizon; samples below
    // the surface are returned as None (weight zero) and the pdf is 0 there, so the pdf
    // integrates to < 1 over the sphere and the harness must account for the missing mass.
    let r_dir = Vec3::new(0.8, 0.0, 0.25).normalize();
    let frame = Frame::from_z(r_dir);
    let (pd, n) = (0.3f32, 8.0f32);
    let pdf = |v: Vec3| {
        if v.z <= 0.0 {
            return 0.0;
        }
        pd * cosine_hemisphere_pdf(v) + (1.0 - pd) * cos_lobe_pdf(frame.to_local(v), n)
    };
    let r = chi2::test(
        &SphereCap::FULL,
        |u| {
            let v = if u.x < pd {
                square_to_cosine_hemisphere(uv(u))
            } else {
                frame.to_world(square_to_cos_lobe(uv(u), n))
            };
            (v.z > 0.0).then_some(v)
        },
        pdf,
        &cfg(31),
    );
    assert!(r.passed, "{r}");
    assert!(r.pdf_integral < 0.97 && r.unbinned > 0, "{r}");
}

#[test]
fn concentric_disk_fits() {
    // (r², φ/2π) of a uniform disk point is uniform on [0,1)²: no disk edge cuts a bin.
    let r = chi2::test(
        &Square,
        |u| {
            let p = square_to_concentric_disk(uv(u));
            let mut phi = p.y.atan2(p.x) / (2.0 * std::f32::consts::PI);
            if phi < 0.0 {
                phi += 1.0;
            }
            Some(Vec2::new(p.length_squared().min(ONE_MINUS_EPSILON), phi.min(ONE_MINUS_EPSILON)))
        },
        |_| 1.0,
        &ChiSquareConfig { resolution: (32, 32), ..cfg(40) },
    );
    assert!(r.passed, "{r}");
}

fn ramp_weights(n: usize) -> Vec<f32> {
    (0..n).map(|i| if i % 7 == 3 { 0.0 } else { 1.0 + ((i * 37) % 11) as f32 }).collect()
}

/// Weights 10^(8 i/(n−1)): a dynamic range of 10⁸.
fn wide_weights(n: usize) -> Vec<f32> {
    (0..n).map(|i| 10f32.powf(8.0 * i as f32 / (n - 1) as f32)).collect()
}

#[test]
fn cdf_sampler_fits() {
    for (k, w) in [ramp_weights(100), wide_weights(64)].into_iter().enumerate() {
        let d = Distribution1D::new(&w).unwrap();
        let r = chi2::test(&Discrete(w.len()), |u| Some(d.sample(u.x).0), |i| d.pmf_f64(i), &cfg(50 + k as u64));
        assert!(r.passed, "weights {k}: {r}");
    }
}

#[test]
fn alias_table_fits() {
    for (k, w) in [ramp_weights(100), wide_weights(64)].into_iter().enumerate() {
        let a = AliasTable::new(&w).unwrap();
        let r = chi2::test(&Discrete(w.len()), |u| Some(a.sample(u.x).0), |i| a.pmf(i) as f64, &cfg(60 + k as u64));
        assert!(r.passed, "weights {k}: {r}");
        let r =
            chi2::test(&Discrete(w.len()), |u| Some(a.sample_2d(u.x, u.y).0), |i| a.pmf(i) as f64, &cfg(62 + k as u64));
        assert!(r.passed, "weights {k} (2 uniforms): {r}");
    }
}

#[test]
fn single_nonzero_weight() {
    let mut w = vec![0.0f32; 37];
    w[23] = 0.5;
    let d = Distribution1D::new(&w).unwrap();
    let a = AliasTable::new(&w).unwrap();
    for k in 0..10_000 {
        let u = k as f32 / 10_000.0;
        assert_eq!(d.sample(u).0, 23);
        assert_eq!(d.sample(u).1, 1.0);
        assert_eq!(a.sample(u), (23, 1.0));
    }
    // The continuous version: all mass in one texel, binned 8 times finer than the texels.
    let pc = PiecewiseConstant1D::new(&w).unwrap();
    let r = chi2::test(
        &Interval,
        |u| Some(pc.sample(u.x).0),
        |x| pc.pdf(x),
        &ChiSquareConfig { resolution: (37 * 8, 1), ..cfg(70) },
    );
    assert!(r.passed, "{r}");
}

#[test]
fn piecewise_constant_1d_fits() {
    let w = wide_weights(20);
    let pc = PiecewiseConstant1D::new(&w).unwrap();
    let r = chi2::test(
        &Interval,
        |u| Some(pc.sample(u.x).0),
        |x| pc.pdf(x),
        &ChiSquareConfig { resolution: (80, 1), ..cfg(71) },
    );
    assert!(r.passed, "{r}");
}

/// A 16×8 map with a row of zeros, a zero column and a 10⁶ dynamic range.
fn map_16x8() -> Vec<f32> {
    let (w, h) = (16, 8);
    let mut m = vec![0.0f32; w * h];
    for y in 0..h {
        for x in 0..w {
            m[y * w + x] = if y == 2 || x == 5 {
                0.0
            } else {
                let s = ((x as f32 - 9.0).powi(2) + (y as f32 - 3.0).powi(2)) * 0.8;
                (-s).exp() * 1e3 + 1e-3 * (1 + (x * y) % 3) as f32
            };
        }
    }
    m
}

#[test]
fn distribution2d_continuous_fits() {
    let m = map_16x8();
    let d = Distribution2D::new(&m, 16, 8).unwrap();
    let r = chi2::test(
        &Square,
        |u| Some(d.sample(uv(u)).0),
        |p| d.pdf(p),
        &ChiSquareConfig { resolution: (32, 16), ..cfg(80) },
    );
    assert!(r.passed, "{r}");
    let f = FlatDistribution2D::new(&m, 16, 8).unwrap();
    let r = chi2::test(
        &Square,
        |u| Some(f.sample(uv(u)).0),
        |p| f.pdf(p),
        &ChiSquareConfig { resolution: (32, 16), ..cfg(81) },
    );
    assert!(r.passed, "flat: {r}");
}

#[test]
fn both_2d_options_give_the_same_distribution() {
    let m = map_16x8();
    let d = Distribution2D::new(&m, 16, 8).unwrap();
    let f = FlatDistribution2D::new(&m, 16, 8).unwrap();
    for y in 0..8 {
        for x in 0..16 {
            let (a, b) = (d.pmf(x, y), f.pmf(x, y));
            assert!((a - b).abs() <= 1e-6 * a.max(b) + 1e-30, "{x},{y}: {a} vs {b}");
        }
    }
    // Option 1's samples against option 2's pmf, and vice versa.
    let r = chi2::test(
        &Discrete(16 * 8),
        |u| {
            let ((x, y), _, _) = f.sample_discrete(uv(u));
            Some(y * 16 + x)
        },
        |k| d.pmf_f64(k % 16, k / 16),
        &cfg(82),
    );
    assert!(r.passed, "flat vs marginal/conditional pmf: {r}");
    let r = chi2::test(
        &Discrete(16 * 8),
        |u| {
            let ((x, y), p, _) = d.sample_discrete(uv(u));
            assert_eq!(p, d.pmf(x, y));
            Some(y * 16 + x)
        },
        |k| f.pmf(k % 16, k / 16) as f64,
        &cfg(83),
    );
    assert!(r.passed, "marginal/conditional vs flat pmf: {r}");
}

#[test]
fn rescaled_u_within_texel_is_uniform() {
    // The re-scaled u must itself be uniform in the texel, or chained warps are biased.
    let m = map_16x8();
    let d = Distribution2D::new(&m, 16, 8).unwrap();
    let r = chi2::test(
        &Square,
        |u| Some(d.sample_discrete(uv(u)).2),
        |_| 1.0,
        &ChiSquareConfig { resolution: (16, 16), ..cfg(84) },
    );
    assert!(r.passed, "{r}");
}

#[test]
fn pdfs_integrate_to_one() {
    let res = (64, 64);
    let cases: Vec<(&str, f64)> = vec![
        ("sphere", chi2::integrate(&SphereCap::FULL, |_| uniform_sphere_pdf(), res)),
        ("hemisphere", chi2::integrate(&SphereCap::FULL, uniform_hemisphere_pdf, res)),
        ("cosine", chi2::integrate(&SphereCap::FULL, cosine_hemisphere_pdf, res)),
        ("lobe 0", chi2::integrate(&SphereCap::FULL, |v| cos_lobe_pdf(v, 0.0), res)),
        ("lobe 1", chi2::integrate(&SphereCap::FULL, |v| cos_lobe_pdf(v, 1.0), res)),
        ("lobe 20", chi2::integrate(&SphereCap::FULL, |v| cos_lobe_pdf(v, 20.0), (64, 256))),
    ];
    for (name, i) in cases {
        // Simpson is exact to 1e-6 here but for the kink at the horizon of hemisphere pdfs,
        // which falls on a cell edge.
        assert!((i - 1.0).abs() < 1e-5, "{name}: {i}");
    }
    for n in [100.0f32, 1e4, 1e6] {
        // All but (1 − t)^(n+1) ≈ e^-40 of the lobe lies in the cap 1 − cos α ≤ 40/(n+1).
        let cap = SphereCap { pole: Vec3::Z, max_one_minus_cos: 40.0 / (n as f64 + 1.0) };
        let i = chi2::integrate(&cap, |v| cos_lobe_pdf(v, n), (16, 256));
        assert!((i - 1.0).abs() < 1e-5, "lobe {n}: {i}");
    }
    // The disk pdf over the unit disk: the area of the disk is approximated by a grid, so
    // only to the grid's edge error.
    let g = 2000;
    let mut s = 0.0f64;
    for j in 0..g {
        for i in 0..g {
            let p = Vec2::new(-1.0 + 2.0 * (i as f32 + 0.5) / g as f32, -1.0 + 2.0 * (j as f32 + 0.5) / g as f32);
            s += embrace::sampling::warp::concentric_disk_pdf_at(p) as f64;
        }
    }
    let disk = s * 4.0 / (g * g) as f64;
    assert!((disk - 1.0).abs() < 1e-3, "disk {disk}");
    let m = map_16x8();
    let d = Distribution2D::new(&m, 16, 8).unwrap();
    let i = chi2::integrate(&Square, |p| d.pdf(p), (16, 8));
    assert!((i - 1.0).abs() < 1e-5, "distribution2d {i}");
    let pc = PiecewiseConstant1D::new(&wide_weights(20)).unwrap();
    let i = chi2::integrate(&Interval, |x| pc.pdf(x), (20, 1));
    assert!((i - 1.0).abs() < 1e-5, "piecewise 1d {i}");
}

#[test]
fn pdf_of_sample_equals_returned_pdf() {
    for k in 0..2000 {
        let u = Vec2::new(((k * 7919) % 2000) as f32 / 2000.0, (k as f32 + 0.5) / 2000.0);
        for n in [0.0f32, 1.0, 100.0, 1e4] {
            let v = square_to_cos_lobe(u, n);
            // pdf = (n+1)/(2π) cos^n with cos = u.y^(1/(n+1)), i.e. u.y^(n/(n+1)).
            let want = (n as f64 + 1.0) / (2.0 * std::f64::consts::PI) * (u.y as f64).powf(n as f64 / (n as f64 + 1.0));
            let got = cos_lobe_pdf(v, n) as f64;
            assert!((got - want).abs() <= 2e-4 * want, "n={n} u={u:?}: {got} vs {want}");
        }
        let v = square_to_cosine_hemisphere(u);
        assert!((cosine_hemisphere_pdf(v) - u.y.sqrt() / std::f32::consts::PI).abs() < 1e-6);
    }
    let m = map_16x8();
    let d = Distribution2D::new(&m, 16, 8).unwrap();
    let f = FlatDistribution2D::new(&m, 16, 8).unwrap();
    let pc = PiecewiseConstant1D::new(&wide_weights(20)).unwrap();
    for k in 0..4000 {
        let u = Vec2::new(((k * 613) % 4000) as f32 / 4000.0, (k as f32 + 0.25) / 4000.0);
        let (p, pdf) = d.sample(u);
        assert!((d.pdf(p) - pdf).abs() <= 1e-5 * pdf, "{u:?}");
        let (p, pdf) = f.sample(u);
        assert!((f.pdf(p) - pdf).abs() <= 1e-5 * pdf, "{u:?}");
        let (x, pdf, _) = pc.sample(u.x);
        assert!((pc.pdf(x) - pdf).abs() <= 1e-5 * pdf, "{u:?}");
    }
}

#[test]
fn large_map_builds_and_samples_nonzero_texels() {
    let (w, h) = (1024, 512);
    let m: Vec<f32> =
        (0..w * h).map(|k| if (k / w) % 64 == 0 { 0.0 } else { ((k * 2654435761usize) % 1000) as f32 }).collect();
    let d = Distribution2D::new(&m, w, h).unwrap();
    for k in 0..10_000u32 {
        let u = Vec2::new((k.wrapping_mul(2654435761) >> 8) as f32 / 16_777_216.0, (k as f32 + 0.5) / 10_000.0);
        let ((x, y), p, _) = d.sample_discrete(u);
        assert!(m[y * w + x] > 0.0 && p > 0.0);
    }
}

// ---- Negative controls: a harness that cannot fail tests nothing. ----

#[test]
fn rejects_uniform_hemisphere_against_cosine_pdf() {
    let r =
        chi2::test(&SphereCap::FULL, |u| Some(square_to_uniform_hemisphere(uv(u))), cosine_hemisphere_pdf, &cfg(90));
    assert!(!r.passed, "{r}");
}

#[test]
fn rejects_a_lobe_with_the_wrong_exponent() {
    let r =
        chi2::test(&lobe_cap(100.0), |u| Some(square_to_cos_lobe(uv(u), 100.0)), |v| cos_lobe_pdf(v, 105.0), &cfg(91));
    assert!(!r.passed, "{r}");
    // Also where f32 cos α is useless (n = 10⁶): a 5 % wrong exponent is still seen.
    let r = chi2::test(&lobe_cap(1e6), |u| Some(square_to_cos_lobe(uv(u), 1e6)), |v| cos_lobe_pdf(v, 1.05e6), &cfg(96));
    assert!(!r.passed, "{r}");
}

#[test]
fn rejects_a_slightly_wrong_pmf() {
    let w = ramp_weights(100);
    let mut wrong = w.clone();
    // 10 % more on the heaviest bin: an excess of ~10 standard deviations at N = 5·10⁵.
    let k = (0..w.len()).fold(0, |m, i| if w[i] > w[m] { i } else { m });
    wrong[k] *= 1.1;
    let d = Distribution1D::new(&w).unwrap();
    let dw = Distribution1D::new(&wrong).unwrap();
    let r = chi2::test(&Discrete(w.len()), |u| Some(d.sample(u.x).0), |i| dw.pmf_f64(i), &cfg(92));
    assert!(!r.passed, "{r}");
}

#[test]
fn rejects_dropped_samples_and_samples_where_pdf_is_zero() {
    // Weight-zero samples that the pdf does not account for.
    let r = chi2::test(
        &SphereCap::FULL,
        |u| (u.x > 0.02).then(|| square_to_cosine_hemisphere(uv(u))),
        cosine_hemisphere_pdf,
        &cfg(93),
    );
    assert!(!r.passed, "{r}");
    // Samples below the horizon where the pdf is 0.
    let r = chi2::test(&SphereCap::FULL, |u| Some(square_to_uniform_sphere(uv(u))), uniform_hemisphere_pdf, &cfg(94));
    assert!(!r.passed && r.reason.is_some(), "{r}");
    // Non-finite samples.
    let r = chi2::test(&Interval, |u| Some(if u.x < 1e-3 { f32::NAN } else { u.x }), |_| 1.0, &cfg(95));
    assert!(!r.passed && r.reason.is_some(), "{r}");
}
