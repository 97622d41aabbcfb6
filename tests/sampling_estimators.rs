//! Variance reduction measured against theory: control variates, importance sampling,
//! stratification; rejection sampling's efficiency; the transformation-method densities.

use embrace::sampling::chi2::{self, ChiSquareConfig, Interval, Square};
use embrace::sampling::study::estimator::RunningStats;
use embrace::sampling::study::estimator::{
    control_variate, control_variate_optimal, importance_sampled, plain_mc, stratified,
};
use embrace::sampling::study::*;
use glam::Vec2;
use rand_pcg::Pcg32;
use std::f64::consts::E;

fn rng(k: u64) -> Pcg32 {
    Pcg32::new(0x853c_49e6_748f_ea9b ^ k, 0xda3e_39cb_94b9_5bdb ^ (k << 1))
}

/// f = eˣ, g = x on [0,1): Var f = (e² − 1)/2 − (e − 1)², Var g = 1/12,
/// Cov(f, g) = 1 − (e − 1)/2, so 1 − ρ² = 1 − Cov²/(Var f · Var g) ≈ 0.0163.
fn moments() -> (f64, f64, f64) {
    let var_f = (E * E - 1.0) / 2.0 - (E - 1.0).powi(2);
    let var_g = 1.0 / 12.0;
    let cov = 1.0 - (E - 1.0) / 2.0;
    (var_f, var_g, cov)
}

/// The ratio of the variances of the estimators themselves, measured over K independent runs
/// of each: Var[CV]/Var[plain] → 1 − ρ² (optimal β) and (Var f + Var g − 2 Cov)/Var f (β = 1).
/// A variance from K runs has relative standard error sqrt(2/(K − 1)); the ratio of two
/// independent ones sqrt(4/(K − 1)) (≈ 0.03 for K = 4000), and we allow 3.5 of those.
#[test]
fn control_variate_variance_ratio_matches_one_minus_rho_squared() {
    let (var_f, var_g, cov) = moments();
    let rho2 = cov * cov / (var_f * var_g);
    let f = |x: f64| x.exp();
    let g = |x: f64| x;
    let (k, n) = (4000, 256);
    let (mut plain, mut cv_opt, mut cv_one) =
        (RunningStats::default(), RunningStats::default(), RunningStats::default());
    let mut reported = RunningStats::default();
    for run in 0..k {
        let p = plain_mc(f, n, &mut rng(3 * run));
        let (c, beta) = control_variate_optimal(f, g, 0.5, n, &mut rng(3 * run + 1));
        let c1 = control_variate(f, |x| 1.0 + x, 1.5, n, &mut rng(3 * run + 2));
        plain.push(p.value);
        cv_opt.push(c.value);
        cv_one.push(c1.value);
        reported.push((c.std_error / p.std_error).powi(2));
        assert!((beta - cov / var_g).abs() < 0.2, "beta {beta}");
    }
    let rel = 3.5 * (4.0 / (k as f64 - 1.0)).sqrt();
    let ratio_opt = cv_opt.variance() / plain.variance();
    let want_opt = 1.0 - rho2;
    let ratio_one = cv_one.variance() / plain.variance();
    let want_one = (var_f + var_g - 2.0 * cov) / var_f;
    let msg = format!(
        "optimal: {ratio_opt:.5} vs 1-rho^2 = {want_opt:.5}; unit: {ratio_one:.4} vs {want_one:.4}; \
         mean reported ratio {:.5}; tolerance ±{:.0} %",
        reported.mean(),
        rel * 100.0
    );
    eprintln!("{msg}");
    assert!((ratio_opt / want_opt - 1.0).abs() < rel, "{msg}");
    assert!((ratio_one / want_one - 1.0).abs() < rel, "{msg}");
    // Each run's own standard errors give the same ratio: averaged over K runs, their noise
    // is ~sqrt(2/n)/sqrt(K) relative.
    assert!((reported.mean() / want_opt - 1.0).abs() < 0.05, "{msg}");
    // Plain MC's variance matches Var f / n.
    assert!((plain.variance() * n as f64 / var_f - 1.0).abs() < 3.5 * (2.0 / (k as f64 - 1.0)).sqrt(), "{msg}");
}

#[test]
fn importance_and_stratified_sampling_reduce_variance() {
    let f = |x: f64| x.exp();
    let exact = E - 1.0;
    let n = 4096;
    let p = plain_mc(f, n, &mut rng(10));
    // p(x) = 2(1 + x)/3 ~ eˣ: inverse CDF x = −1 + sqrt(1 + 3u).
    let is = importance_sampled(
        f,
        |u| {
            let x = -1.0 + (1.0 + 3.0 * u).sqrt();
            (x, 2.0 * (1.0 + x) / 3.0)
        },
        n,
        &mut rng(11),
    );
    let st = stratified(f, 1024, 4, &mut rng(12));
    for e in [p, is, st] {
        assert!((e.value - exact).abs() < 4.0 * e.std_error, "{e:?}");
    }
    // Var of f/p: ∫ e²ˣ/p − I² (numerically ≈ 0.0269 vs 0.242 for plain MC).
    assert!(is.std_error < 0.5 * p.std_error, "{is:?} vs {p:?}");
    // Stratification of a smooth f: per-stratum variance ~ (f'/K)²/12, far below Var f.
    assert!(st.std_error < 0.01 * p.std_error, "{st:?} vs {p:?}");
}

/// Efficiency = accepted/tried is binomial with mean area / (MAX (b − a)); here
/// ∫₀^π sin = 2, MAX = 1.25, so 2/(1.25 π) ≈ 0.509; we allow 3 standard errors.
#[test]
fn rejection_efficiency_matches_area_ratio() {
    let (a, b, max) = (0.0f32, std::f32::consts::PI, 1.25f32);
    let want = 2.0 / (max as f64 * (b - a) as f64);
    let e = measure_rejection_efficiency(|x| x.sin(), a, b, max, 200_000, &mut rng(20)).unwrap();
    assert!((e.efficiency() - want).abs() < 3.0 * e.std_error(), "{} vs {want} (se {})", e.efficiency(), e.std_error());
    // A tighter box is more efficient: MAX = 1 gives 2/π.
    let tight = measure_rejection_efficiency(|x| x.sin(), a, b, 1.0, 200_000, &mut rng(21)).unwrap();
    assert!((tight.efficiency() - 2.0 / std::f64::consts::PI).abs() < 3.0 * tight.std_error());
    // Mean tries per accepted sample is 1/efficiency (geometric).
    let mut r = rng(22);
    let mut tries = RunningStats::default();
    for _ in 0..20_000 {
        let (x, t) = rejection_sample(|x| x.sin(), a, b, max, &mut r).unwrap();
        assert!((a..=b).contains(&x));
        tries.push(t as f64);
    }
    let geo_se = ((1.0 - want) / (want * want) / 20_000.0).sqrt();
    assert!((tries.mean() - 1.0 / want).abs() < 3.0 * geo_se, "{}", tries.mean());
}

/// The rejection sampler's accepted samples follow the normalised pdf sin(x)/2 on [0, π].
#[test]
fn rejection_samples_fit_their_pdf() {
    let mut r = rng(23);
    let res = chi2::test(
        &Interval,
        |_| {
            let (x, _) = rejection_sample(|x| x.sin(), 0.0, std::f32::consts::PI, 1.25, &mut r).unwrap();
            Some(x / std::f32::consts::PI)
        }, // Density of y = x/π: π·sin(πy)/2.
        |y| std::f32::consts::FRAC_PI_2 * (std::f32::consts::PI * y).sin(),
        &ChiSquareConfig { samples: 200_000, resolution: (50, 1), seed: 24, ..Default::default() },
    );
    assert!(res.passed, "{res}");
}

#[test]
fn transformation_method_densities_fit() {
    let cfg =
        |seed| ChiSquareConfig { samples: 200_000, resolution: (64, 1), seed, num_tests: 4, ..Default::default() };
    // Exponential on [0, ∞), mapped to [0,1) by y = 1 − e^(−x) ... which would be uniform and
    // hide errors; instead test x/4 on [0,1) with the density 4λe^(−4λy), mass beyond 4
    // unbinned (expected e^(−4λ)).
    let ex = Exponential::new(0.7).unwrap();
    let r = chi2::test(&Interval, |u| Some(ex.sample(u.x).0 / 4.0), |y| 4.0 * ex.pdf(4.0 * y), &cfg(30));
    assert!(r.passed && r.unbinned > 0, "exponential: {r}");
    let pw = PowerDensity::new(2.5, 0.0, 1.0).unwrap();
    let r = chi2::test(&Interval, |u| Some(pw.sample(u.x).0), |x| pw.pdf(x), &cfg(31));
    assert!(r.passed, "power: {r}");
    let lin = LinearDensity::new(0.0, 1.0, 3.0, 0.5).unwrap();
    let r = chi2::test(&Interval, |u| Some(lin.sample(u.x).0), |x| lin.pdf(x), &cfg(32));
    assert!(r.passed, "linear: {r}");
    for k in 0..100 {
        let u = k as f32 / 100.0;
        for (x, p, q) in [
            (ex.sample(u).0, ex.sample(u).1, ex.pdf(ex.sample(u).0)),
            (pw.sample(u).0, pw.sample(u).1, pw.pdf(pw.sample(u).0)),
            (lin.sample(u).0, lin.sample(u).1, lin.pdf(lin.sample(u).0)),
        ] {
            assert!((p - q).abs() <= 1e-5 * q.max(1.0), "x={x}: {p} vs {q}");
        }
    }
    assert!((chi2::integrate(&Interval, |x| pw.pdf(x), (64, 1)) - 1.0).abs() < 1e-4);
    assert!((chi2::integrate(&Interval, |x| lin.pdf(x), (8, 1)) - 1.0).abs() < 1e-6);
}

#[test]
fn tabulated_2d_density_fits() {
    let vals: Vec<f32> = (0..6 * 4).map(|k| ((k * 7) % 5) as f32).collect();
    let t = Tabulated2D::new(&vals, 6, 4, Vec2::new(-1.0, 2.0), Vec2::new(2.0, 3.0)).unwrap();
    let r = chi2::test(
        &Square,
        |u| {
            let (p, _) = t.sample(Vec2::new(u.y, u.z));
            Some((p - Vec2::new(-1.0, 2.0)) / Vec2::new(3.0, 1.0))
        },
        |q| 3.0 * t.pdf(Vec2::new(-1.0, 2.0) + q * Vec2::new(3.0, 1.0)),
        &ChiSquareConfig { samples: 200_000, resolution: (12, 8), seed: 40, ..Default::default() },
    );
    assert!(r.passed, "{r}");
}

/// t = cos α of a cos^n Phong lobe, p(t) = (n+1) tⁿ on [0,1], by the three methods the lecture
/// compares: the transformation method, plain rejection in [0,1]×[0,n+1] and the Ziggurat
/// method. Each fits the pdf; rejection takes n+1 proposals per sample (within its standard
/// error), the ziggurat of 128 layers fewer than 1.1.
#[test]
fn cos_power_by_inverse_rejection_and_ziggurat_fits_its_pdf() {
    let cfg =
        |seed| ChiSquareConfig { samples: 200_000, resolution: (256, 1), seed, num_tests: 9, ..Default::default() };
    // A t within 2⁻²⁵ of 1 rounds to 1 in f32; it belongs to the last bin.
    let last = |t: f32| t.min(embrace::sampling::ONE_MINUS_EPSILON);
    for (k, n) in [1.0f32, 10.0, 100.0].into_iter().enumerate() {
        let k = k as u64;
        let pdf = move |t: f32| (n + 1.0) * t.powf(n);
        let inverse = PowerDensity::new(n, 0.0, 1.0).unwrap();
        let r = chi2::test(&Interval, |u| Some(last(inverse.sample(u.x).0)), pdf, &cfg(70 + k));
        assert!(r.passed, "inverse, n = {n}: {r}");

        let mut proposals = RunningStats::default();
        let mut rej = rng(80 + k);
        let r = chi2::test(
            &Interval,
            |_| {
                let (t, tries) = rejection_sample(pdf, 0.0, 1.0, n + 1.0, &mut rej).unwrap();
                proposals.push(tries as f64);
                Some(last(t))
            },
            pdf,
            &cfg(90 + k),
        );
        assert!(r.passed, "rejection, n = {n}: {r}");
        // Proposals per sample are geometric with p = 1/(n+1): mean n+1, variance (1−p)/p².
        let p = 1.0 / (n as f64 + 1.0);
        let se = ((1.0 - p) / (p * p) / proposals.count() as f64).sqrt();
        assert!(
            (proposals.mean() - 1.0 / p).abs() < 4.0 * se,
            "rejection, n = {n}: {} proposals per sample",
            proposals.mean()
        );

        let z = Ziggurat::new(OneMinusPower::new(n as f64).unwrap(), 128).unwrap();
        let mut zig_proposals = RunningStats::default();
        let mut zr = rng(100 + k);
        let r = chi2::test(
            &Interval,
            |_| {
                let (x, tries) = z.sample(&mut zr);
                zig_proposals.push(tries as f64);
                Some(last((1.0 - x) as f32))
            },
            pdf,
            &cfg(110 + k),
        );
        assert!(r.passed, "ziggurat, n = {n}: {r}");
        eprintln!(
            "n = {n}: rejection {:.3}, ziggurat {:.4} proposals per sample",
            proposals.mean(),
            zig_proposals.mean()
        );
        assert!(zig_proposals.mean() < 1.1, "ziggurat, n = {n}: {} proposals per sample", zig_proposals.mean());
    }
}
