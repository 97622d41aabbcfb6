//! Chi-square tests of `Phong::sample` against `Phong::pdf`, over exponents, ρd/ρs mixes and
//! viewing angles, plus negative controls that must be rejected.
//!
//! The statistic, pooling and Šidák-corrected p-value come from the sampling module's harness
//! (`chi2::test_counts`); the domain is our own. The harness's `SphereCap` domain integrates each bin by
//! Simpson's rule on (φ, cos θ) about +Z, which is exact for smooth densities but not for this one:
//! the pdf jumps to 0 at the horizon (a Simpson node, evaluated as 0 for the bin above it too), the
//! horizon cuts through bins about R, and for n ≥ 100 the lobe is narrower than a bin. So:
//! - bins are (φ, t = 1 − cos α) about the mirror direction R, on the **whole sphere**, with graded t
//!   edges: 16 uniform bins over the cap that holds 99.9 % of the cos^n lobe (so a 10⁻³ rad lobe is
//!   resolved as well as a wide one), then bins of doubling width up to t = 1 (the lobe's tail), and
//!   8 over the back hemisphere of R;
//! - each bin's expected mass is integrated with Gauss–Legendre in t and, for each t, over the exact
//!   φ-intervals above the horizon (z > 0 ⇔ cos φ > −cot α cot θr with φ measured from the normal's
//!   side), where the pdf is smooth: the expected counts are accurate to ~10⁻⁸ whatever n and wo.
//!
//! `None` samples (lobe directions below the surface) form the harness's extra category, expected
//! N(1 − Σ bins), so a pdf whose total mass is wrong still fails.

use embrace::bsdf::{Phong, MAX_EXPONENT};
use embrace::sampling::chi2::{self, test_counts, ChiSquareConfig, ChiSquareResult, SphereCap};
use embrace::Rgb;
use glam::{DVec3, Vec2, Vec3};
use rand_core::RngCore;
use rand_pcg::Pcg32;
use std::f64::consts::PI;

const EXPONENTS: [f32; 6] = [0.0, 1.0, 10.0, 100.0, 1000.0, 1e4];
const ANGLES_DEG: [f32; 4] = [0.0, 45.0, 80.0, 89.0];

/// 8-point Gauss–Legendre nodes and weights on [−1, 1].
const GL8: [(f64, f64); 8] = [
    (-0.960_289_856_497_536_3, 0.101_228_536_290_376_3),
    (-0.796_666_477_413_626_7, 0.222_381_034_453_374_5),
    (-0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (-0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_5),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_3),
];

/// (label, ρd, ρs): pure diffuse, pure specular, 50/50, coloured.
fn mixes() -> [(&'static str, Rgb, Rgb); 4] {
    [
        ("diffuse", Rgb::splat(0.8), Rgb::ZERO),
        ("specular", Rgb::ZERO, Rgb::splat(0.9)),
        ("50/50", Rgb::splat(0.5), Rgb::splat(0.5)),
        ("coloured", Rgb::new(0.6, 0.3, 0.1), Rgb::new(0.1, 0.4, 0.2)),
    ]
}

/// wo at `deg` from the normal, at an arbitrary azimuth.
fn wo_at(deg: f32) -> Vec3 {
    let (t, p) = (deg.to_radians(), 0.7f32);
    Vec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos()).normalize()
}

/// 1 − c for the cos^n lobe's 99.9 % cap: P(cos α < c) = c^(n+1) = 10⁻³.
fn lobe_cap_t(n: f32) -> f64 {
    -((1e-3f64).ln() / (n as f64 + 1.0)).exp_m1()
}

/// The whole sphere binned in (φ, t = 1 − cos α) about R = mirror(wo), φ from e1 (towards the
/// normal), with graded t edges (see the module comment).
struct LobeBins {
    e1: DVec3,
    e2: DVec3,
    e3: DVec3,
    /// sin θr, cos θr of R from the normal.
    st: f64,
    ct: f64,
    nphi: usize,
    t_edges: Vec<f64>,
}

impl LobeBins {
    fn new(wo: Vec3, n: f32, nphi: usize) -> Self {
        let e3 = DVec3::new(-wo.x as f64, -wo.y as f64, wo.z as f64).normalize();
        let z_perp = DVec3::Z - e3 * e3.z;
        let e1 = if z_perp.length() > 1e-12 { z_perp.normalize() } else { DVec3::X };
        let e2 = e3.cross(e1);
        let mut t_edges = Vec::new();
        let t_cap = lobe_cap_t(n).min(1.0);
        for i in 0..16 {
            t_edges.push(t_cap * i as f64 / 16.0);
        }
        // Doubling widths beyond the cap: the lobe's tail e^(−n t) stays resolved by the
        // quadrature in each bin (n·t spans 6.9 → 13.8 → …), whatever n is.
        let mut t = t_cap;
        while t < 1.0 {
            t_edges.push(t);
            t *= 2.0;
        }
        for i in 0..=8 {
            t_edges.push(1.0 + i as f64 / 8.0);
        }
        LobeBins { e1, e2, e3, st: z_perp.length().min(1.0), ct: e3.z, nphi, t_edges }
    }

    fn bins(&self) -> usize {
        self.nphi * (self.t_edges.len() - 1)
    }

    /// The bin of direction `w`; t from (x² + y²)/(|w|(|w| + z)) near R to keep its digits.
    fn bin_of(&self, w: Vec3) -> usize {
        let w = w.as_dvec3();
        let (x, y, z) = (w.dot(self.e1), w.dot(self.e2), w.dot(self.e3));
        let len = w.length();
        let t = if z > 0.0 { (x * x + y * y) / (len * (len + z)) } else { 1.0 - z / len };
        let j = self.t_edges.partition_point(|&e| e <= t).clamp(1, self.t_edges.len() - 1) - 1;
        let phi = y.atan2(x).rem_euclid(2.0 * PI);
        let i = ((phi / (2.0 * PI) * self.nphi as f64) as usize).min(self.nphi - 1);
        j * self.nphi + i
    }

    /// Direction at (φ, t).
    fn direction(&self, phi: f64, t: f64) -> Vec3 {
        let ca = 1.0 - t;
        let sa = (t * (2.0 - t)).max(0.0).sqrt();
        let (sp, cp) = phi.sin_cos();
        (self.e3 * ca + (self.e1 * cp + self.e2 * sp) * sa).as_vec3()
    }

    /// The φ-intervals of [0, 2π) above the horizon at cone angle t: cos φ > k.
    fn above(&self, t: f64) -> Vec<(f64, f64)> {
        let ca = 1.0 - t;
        let sa = (t * (2.0 - t)).max(0.0).sqrt();
        let (a, b) = (ca * self.ct, sa * self.st);
        // z(φ) = a + b cos φ, b ≥ 0.
        if a - b >= 0.0 {
            return vec![(0.0, 2.0 * PI)];
        }
        if a + b <= 0.0 {
            return vec![];
        }
        let h = (-a / b).clamp(-1.0, 1.0).acos();
        vec![(0.0, h), (2.0 * PI - h, 2.0 * PI)]
    }

    /// The cone angles t where the horizon crosses the φ edge p (for each bin edge p): there
    /// cos α cos θr + sin α sin θr cos p = 0, i.e. α = π/2 + atan(tan θr cos p). Between these,
    /// each bin's above-horizon φ-range changes smoothly with t.
    fn horizon_crossings(&self) -> Vec<f64> {
        if self.st <= 1e-12 {
            return vec![1.0];
        }
        (0..=self.nphi)
            .map(|i| {
                let p = 2.0 * PI * i as f64 / self.nphi as f64;
                let alpha = 0.5 * PI + (self.st / self.ct * p.cos()).atan();
                1.0 - alpha.cos()
            })
            .collect()
    }

    /// Expected mass per bin of `pdf`: Gauss–Legendre in t on the pieces of each t bin between
    /// horizon crossings, and in φ over each above-horizon piece of the bin (dω = dφ dt here).
    fn expected(&self, pdf: impl Fn(Vec3) -> f32) -> Vec<f64> {
        let mut out = vec![0.0; self.bins()];
        let dphi = 2.0 * PI / self.nphi as f64;
        let crossings = self.horizon_crossings();
        for j in 0..self.t_edges.len() - 1 {
            let (t0, t1) = (self.t_edges[j], self.t_edges[j + 1]);
            let mut cuts: Vec<f64> = crossings.iter().copied().filter(|&c| c > t0 && c < t1).collect();
            cuts.push(t0);
            cuts.push(t1);
            cuts.sort_by(f64::total_cmp);
            cuts.dedup();
            for piece in cuts.windows(2) {
                self.add_t_piece(&pdf, j, piece[0], piece[1], dphi, &mut out);
            }
        }
        out
    }

    /// Adds ∫ over t ∈ [t0, t1] of t bin `j` to each φ bin.
    fn add_t_piece(&self, pdf: &impl Fn(Vec3) -> f32, j: usize, t0: f64, t1: f64, dphi: f64, out: &mut [f64]) {
        for (xt, wt) in GL8 {
            let t = 0.5 * (t0 + t1) + 0.5 * (t1 - t0) * xt;
            let wt = wt * 0.5 * (t1 - t0);
            let pieces = self.above(t);
            for i in 0..self.nphi {
                let (p0, p1) = (i as f64 * dphi, (i + 1) as f64 * dphi);
                for &(a, b) in &pieces {
                    let (lo, hi) = (a.max(p0), b.min(p1));
                    if hi <= lo {
                        continue;
                    }
                    let mut s = 0.0;
                    for (xp, wp) in GL8 {
                        let phi = 0.5 * (lo + hi) + 0.5 * (hi - lo) * xp;
                        s += wp * pdf(self.direction(phi, t)) as f64;
                    }
                    out[j * self.nphi + i] += wt * s * 0.5 * (hi - lo);
                }
            }
        }
    }
}

/// The harness settings: `num_tests` for the Šidák correction over the family.
fn config(num_tests: usize, seed: u64) -> ChiSquareConfig {
    ChiSquareConfig {
        samples: 200_000,
        seed,
        resolution: (36, 18),
        alpha: 1e-3,
        num_tests,
        min_expected: 5.0,
        quadrature: 8,
    }
}

/// Histograms `cfg.samples` draws of `sample` (three uniforms in (0, 1), PCG32) in the
/// lobe bins of (wo, n) and tests them against `pdf` with the harness's statistics.
fn lobe_test(
    wo: Vec3,
    n: f32,
    mut sample: impl FnMut(Vec3) -> Option<Vec3>,
    pdf: impl Fn(Vec3) -> f32,
    cfg: &ChiSquareConfig,
) -> ChiSquareResult {
    let bins = LobeBins::new(wo, n, cfg.resolution.0);
    let expected = bins.expected(pdf);
    let mut rng = Pcg32::new(cfg.seed, 0xda3e_39cb_94b9_5bdb);
    // Open-interval uniforms (k + ½)/2²³ (23 bits, so the largest, 1 − 2⁻²⁴, is an f32 below
    // 1): an exact u = 0 turns a cosine or lobe sample into a horizon direction (cos θ = 0,
    // weight zero, returned as None) with probability 2⁻²⁴, and a None where the pdf has all its
    // mass on the bins is, rightly, an outright failure.
    let mut uniform = || ((rng.next_u32() >> 9) as f32 + 0.5) / (1u32 << 23) as f32;
    let mut observed = vec![0.0; bins.bins()];
    let (mut unbinned, mut bad) = (0usize, None);
    for _ in 0..cfg.samples {
        let u = Vec3::new(uniform(), uniform(), uniform());
        match sample(u) {
            None => unbinned += 1,
            Some(w) if w.is_finite() && w.length_squared() > 0.0 => observed[bins.bin_of(w)] += 1.0,
            Some(w) => {
                bad.get_or_insert(format!("invalid direction {w}"));
            }
        }
    }
    test_counts(&observed, &expected, unbinned, bad, cfg)
}

/// `lobe_test` of a Phong's own sample against its own pdf.
fn test_phong(p: &Phong, wo: Vec3, cfg: &ChiSquareConfig) -> ChiSquareResult {
    lobe_test(wo, p.exponent(), |u| p.sample(wo, u.x, Vec2::new(u.y, u.z)).map(|s| s.wi), |w| p.pdf(wo, w), cfg)
}

/// The configurations of the main grid (pure diffuse once: n does not change it).
fn grid() -> Vec<(String, Phong, Vec3)> {
    let mut v = Vec::new();
    for (label, d, s) in mixes() {
        for n in EXPONENTS {
            if s == Rgb::ZERO && n != 0.0 {
                continue;
            }
            for deg in ANGLES_DEG {
                v.push((format!("{label} n={n} wo={deg}°"), Phong::new(d, s, n), wo_at(deg)));
            }
        }
    }
    v
}

#[test]
fn sample_matches_pdf_chi_square() {
    let configs = grid();
    let num_tests = configs.len();
    let mut failures = Vec::new();
    for (k, (label, p, wo)) in configs.iter().enumerate() {
        let r = test_phong(p, *wo, &config(num_tests, 1000 + k as u64));
        // A correct pdf over the whole sphere: the bins hold 1 − (lost lobe mass) ≤ 1.
        assert!(r.pdf_integral <= 1.0 + 1e-4, "{label}: {r}");
        if std::env::var_os("BSDF_CHI2_VERBOSE").is_some() {
            eprintln!("{label}: {r}");
        }
        if !r.passed {
            failures.push(format!("{label}: {r}"));
        }
    }
    assert!(failures.is_empty(), "{} of {num_tests} tests failed:\n{}", failures.len(), failures.join("\n"));
}

/// Cross-check with the harness's own sphere tests where their Simpson quadrature is valid:
/// pure diffuse (continuous at the horizon) on the whole sphere, and a lobe cap that the horizon
/// does not cut (n = 100 at wo = 45°: the 99.9 % cap reaches 21° from R, R is 45° up).
#[test]
fn harness_sphere_tests_agree() {
    let p = Phong::new(Rgb::splat(0.8), Rgb::ZERO, 0.0);
    for deg in [0.0, 80.0] {
        let wo = wo_at(deg);
        let r = chi2::test(
            &SphereCap::FULL,
            |u| p.sample(wo, u.x, Vec2::new(u.y, u.z)).map(|s| s.wi),
            |w| p.pdf(wo, w),
            &config(3, 31),
        );
        assert!(r.passed, "diffuse, wo {deg}°: {r}");
    }
    let wo = wo_at(45.0);
    let p = Phong::new(Rgb::splat(0.3), Rgb::splat(0.6), 100.0);
    let cap = SphereCap { pole: Vec3::new(-wo.x, -wo.y, wo.z), max_one_minus_cos: lobe_cap_t(100.0) };
    let r =
        chi2::test(&cap, |u| p.sample(wo, u.x, Vec2::new(u.y, u.z)).map(|s| s.wi), |w| p.pdf(wo, w), &config(3, 32));
    assert!(r.passed, "n = 100 cap: {r}");
}

/// The seed's slip: ps /= (pd + ps) after pd was already normalised. Sampling picks the diffuse
/// branch with the (correct) pd, but a pdf built with the slipped ps claims the wrong mixture;
/// it must be rejected, and the same construction with the corrected weights accepted.
#[test]
fn negative_control_seed_normalisation_slip_is_rejected() {
    let (d, s, n) = (Rgb::splat(0.2), Rgb::splat(0.6), 10.0);
    let p = Phong::new(d, s, n);
    let diffuse = Phong::new(d, Rgb::ZERO, n);
    let lobe = Phong::new(Rgb::ZERO, s, n);
    let (mut pd, mut ps) = (0.2f32, 0.6f32);
    pd /= pd + ps;
    ps /= pd + ps; // 0.706 instead of 0.75
    for deg in [0.0, 45.0] {
        let wo = wo_at(deg);
        let sample = |u: Vec3| p.sample(wo, u.x, Vec2::new(u.y, u.z)).map(|s| s.wi);
        let slipped = |w: Vec3| pd * diffuse.pdf(wo, w) + ps * lobe.pdf(wo, w);
        let r = lobe_test(wo, n, sample, slipped, &config(1, 7));
        assert!(!r.passed, "slipped pdf accepted at wo {deg}°: {r}");
        let fixed = |w: Vec3| 0.25 * diffuse.pdf(wo, w) + 0.75 * lobe.pdf(wo, w);
        let r = lobe_test(wo, n, sample, fixed, &config(1, 7));
        assert!(r.passed, "corrected mixture rejected at wo {deg}°: {r}");
    }
}

/// The test has power where the lobe is tiny: an n = 10⁴ sampler claimed as n = 1.1·10⁴ (5 %
/// narrower) is rejected, and so is a pdf normalised with n + 2 instead of n + 1 (at n = 10).
#[test]
fn negative_control_wrong_lobe_is_rejected() {
    let wo = wo_at(45.0);
    let p = Phong::new(Rgb::ZERO, Rgb::ONE, 1e4);
    let claimed = Phong::new(Rgb::ZERO, Rgb::ONE, 1.1e4);
    let r = lobe_test(
        wo,
        1e4,
        |u| p.sample(wo, u.x, Vec2::new(u.y, u.z)).map(|s| s.wi),
        |w| claimed.pdf(wo, w),
        &config(1, 11),
    );
    assert!(!r.passed, "n = 1.1e4 pdf accepted for an n = 1e4 sampler: {r}");

    let p = Phong::new(Rgb::ZERO, Rgb::ONE, 10.0);
    let r = lobe_test(
        wo,
        10.0,
        |u| p.sample(wo, u.x, Vec2::new(u.y, u.z)).map(|s| s.wi),
        |w| p.pdf(wo, w) * 12.0 / 11.0,
        &config(1, 12),
    );
    assert!(!r.passed, "(n+2)-normalised pdf accepted: {r}");
}

/// n = 10⁶ (the clamp): the lobe is ~0.06° wide; the graded bins still resolve it.
#[test]
fn max_exponent_lobe_chi_square() {
    for deg in [0.0, 80.0, 89.0] {
        let wo = wo_at(deg);
        for (d, s) in [(Rgb::splat(0.1), Rgb::splat(0.9)), (Rgb::ZERO, Rgb::ONE)] {
            let p = Phong::new(d, s, MAX_EXPONENT);
            let r = test_phong(&p, wo, &config(6, 21));
            assert!(r.passed, "n = 1e6, ρs {s}, wo {deg}°: {r}");
        }
    }
}

/// A fuller grid (more samples, finer bins, more angles and exponents); slow in the dev profile:
/// `cargo test --release --test bsdf_chi2 -- --ignored`.
#[test]
#[ignore]
fn sample_matches_pdf_chi_square_full() {
    let exps = [0.0, 0.5, 1.0, 3.0, 10.0, 30.0, 100.0, 1000.0, 1e4, 1e5, MAX_EXPONENT];
    let angles = [0.0, 20.0, 45.0, 60.0, 80.0, 85.0, 89.0, 89.9];
    let mut configs = Vec::new();
    for (label, d, s) in mixes() {
        for n in exps {
            for deg in angles {
                configs.push((format!("{label} n={n} wo={deg}°"), Phong::new(d, s, n), wo_at(deg)));
            }
        }
    }
    let num_tests = configs.len();
    let mut failures = Vec::new();
    for (k, (label, p, wo)) in configs.iter().enumerate() {
        let cfg = ChiSquareConfig { samples: 2_000_000, resolution: (64, 32), ..config(num_tests, 5000 + k as u64) };
        let r = test_phong(p, *wo, &cfg);
        if !r.passed {
            failures.push(format!("{label}: {r}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
