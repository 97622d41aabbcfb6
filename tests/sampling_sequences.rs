//! Sample generators: convergence rates, the curse of dimension for pairwise stratification,
//! per-pixel scrambling and order-independent determinism.

use embrace::sampling::study::convergence::{
    disk_2d, estimate_pixel, log_log_slope, product, rmse_curve, smooth_2d, ConvergencePoint, DISK_2D_INTEGRAL,
    SMOOTH_2D_INTEGRAL,
};
use embrace::sampling::{PixelSampler, Sampler, SamplerKind};

fn slope(
    kind: SamplerKind,
    dims: usize,
    f: &impl Fn(&[f32]) -> f64,
    exact: f64,
    ns: &[u32],
    pixels: u32,
) -> (f64, Vec<ConvergencePoint>) {
    let c = rmse_curve(kind, 2024, dims, f, exact, ns, pixels);
    (log_log_slope(&c), c)
}

/// RMSE against N = 16 … 65536 over 64 pixels (independent scramblings) of x·e^(xy).
/// One RMSE from 64 pixels is known to ~1/sqrt(2·64) ≈ 9 %, so over ln(65536/16) the slope
/// has a standard error of ~0.02; the bounds sit ≥ 5 of those away from what we measure
/// (random −0.50, stratified −1.00, nrooks −0.50, halton −0.98, sobol −1.39).
#[test]
fn convergence_slopes() {
    let ns = [16, 64, 256, 1024, 4096, 16384, 65536];
    let pixels = 64;
    let mut report = String::new();
    let random = rmse_curve(SamplerKind::Random, 2024, 2, &smooth_2d, SMOOTH_2D_INTEGRAL, &ns, pixels);
    for &kind in SamplerKind::all() {
        let (s, c) = slope(kind, 2, &smooth_2d, SMOOTH_2D_INTEGRAL, &ns, pixels);
        report += &format!("{kind}: slope {s:.3} {:?}\n", c.iter().map(|p| p.rmse).collect::<Vec<_>>());
        match kind {
            SamplerKind::Random => assert!((s + 0.5).abs() < 0.1, "{report}"),
            // Latin hypercube removes the additive part of the variance only: the rate stays
            // N^-1/2 with a smaller constant (x·e^(xy) is mostly additive).
            SamplerKind::NRooks => {
                assert!((s + 0.5).abs() < 0.1, "{report}");
                assert!(c.iter().zip(&random).all(|(a, b)| a.rmse < 0.6 * b.rmse), "{report}");
            }
            _ => assert!(s <= -0.7, "{report}"),
        }
    }
    eprintln!("{report}");
}

/// A discontinuous integrand (a disk's edge, as at a shadow boundary): stratified and QMC
/// generators fall back to about N^-3/4 (the theory for an edge in 2D), random stays at N^-1/2.
/// Measured with 64 pixels: random −0.50, stratified −0.74, nrooks −0.50, halton −0.76, sobol −0.74.
#[test]
fn convergence_slopes_discontinuous() {
    let ns = [16, 64, 256, 1024, 4096, 16384];
    let mut report = String::new();
    for &kind in SamplerKind::all() {
        let (s, _) = slope(kind, 2, &disk_2d, DISK_2D_INTEGRAL, &ns, 64);
        report += &format!("{kind}: slope {s:.3}\n");
        match kind {
            SamplerKind::Random | SamplerKind::NRooks => {
                assert!((s + 0.5).abs() < 0.12, "{report}")
            }
            _ => assert!((s + 0.75).abs() < 0.12, "{report}"),
        }
    }
    eprintln!("{report}");
}

/// The lecture's warning: stratifying each 2D pair separately does not stratify a
/// 10-dimensional integrand. For Π 2xᵢ the pairwise strata remove the variance of each pair's
/// own terms (ANOVA orders ≤ 2 within a pair: 5·(1/3 + 1/3 + 1/9) of (4/3)¹⁰ − 1 ≈ 16.8, so ~20 %)
/// and nothing else: the variance ratio to `random` stays near 0.8 and the slope near −0.5,
/// while in 2D the same integrand converges much faster than `random`.
#[test]
fn pairwise_stratification_loses_its_advantage_in_10d() {
    let ns = [64, 256, 1024, 4096];
    let pixels = 128;
    let (s2, c2s) = slope(SamplerKind::Stratified, 2, &product, 1.0, &ns, pixels);
    let (_, c2r) = slope(SamplerKind::Random, 2, &product, 1.0, &ns, pixels);
    let (s10, c10s) = slope(SamplerKind::Stratified, 10, &product, 1.0, &ns, pixels);
    let (r10, c10r) = slope(SamplerKind::Random, 10, &product, 1.0, &ns, pixels);
    let last = ns.len() - 1;
    let ratio2 = (c2s[last].rmse / c2r[last].rmse).powi(2);
    let ratio10 = (c10s[last].rmse / c10r[last].rmse).powi(2);
    let report = format!(
        "2D: stratified slope {s2:.3}, variance ratio at N=4096 {ratio2:.4}; \
         10D: stratified slope {s10:.3}, random slope {r10:.3}, variance ratio {ratio10:.3}"
    );
    eprintln!("{report}");
    assert!(s2 < -0.85 && ratio2 < 0.01, "{report}");
    // 128 pixels: each variance is known to ±12.5 % (1σ), the ratio to ~±18 %.
    assert!((s10 + 0.5).abs() < 0.15, "{report}");
    assert!(ratio10 > 0.45 && ratio10 < 1.2, "{report}");
}

#[test]
fn unscrambled_pixels_share_their_sample_sets() {
    for &kind in SamplerKind::all() {
        let mut a = PixelSampler::new(kind, 99, 16, false);
        let mut b = PixelSampler::new(kind, 99, 16, false);
        for i in 0..16 {
            a.start(3, i);
            b.start(70_001, i);
            for _ in 0..20 {
                assert_eq!(a.next_2d(), b.next_2d(), "{kind}");
                assert_eq!(a.next_1d(), b.next_1d(), "{kind}");
            }
        }
        // ... but still depend on the seed.
        let mut c = PixelSampler::new(kind, 100, 16, false);
        a.start(3, 5);
        c.start(3, 5);
        assert_ne!(a.next_2d(), c.next_2d(), "{kind}");
    }
}

/// Correlation of two neighbouring pixels' estimates over many pixel pairs: ~N(0, 1/√pairs)
/// when scrambled (assert |ρ| < 4/√pairs), exactly 1 when not (the negative control).
#[test]
fn scrambled_pixels_are_uncorrelated() {
    let pairs = 400u32;
    let n = 16;
    let f = |x: &[f32]| smooth_2d(x) + x[2] as f64 * x[3] as f64;
    for &kind in SamplerKind::all() {
        for scramble in [true, false] {
            let mut s = PixelSampler::new(kind, 7, n, scramble);
            let (mut a, mut b) = (Vec::new(), Vec::new());
            for k in 0..pairs {
                a.push(estimate_pixel(&mut s, 2 * k, n, 4, &f));
                b.push(estimate_pixel(&mut s, 2 * k + 1, n, 4, &f));
            }
            let rho = correlation(&a, &b);
            if scramble {
                assert!(rho.abs() < 4.0 / (pairs as f64).sqrt(), "{kind}: rho {rho}");
            } else {
                assert!(a == b, "{kind}: unscrambled estimates differ");
            }
        }
    }
}

fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut c, mut va, mut vb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        c += (x - ma) * (y - mb);
        va += (x - ma) * (x - ma);
        vb += (y - mb) * (y - mb);
    }
    c / (va * vb).sqrt()
}

/// Values for (pixel, index) with 40 dimensions of mixed 1D/2D draws.
fn draw(s: &mut PixelSampler, pixel: u32, index: u32) -> Vec<f32> {
    s.start(pixel, index);
    let mut v = Vec::new();
    for k in 0..20 {
        if k % 3 == 0 {
            v.push(s.next_1d());
            v.push(s.next_1d());
        } else {
            let p = s.next_2d();
            v.extend([p.x, p.y]);
        }
    }
    v
}

#[test]
fn values_do_not_depend_on_visiting_order() {
    for &kind in SamplerKind::all() {
        for scramble in [true, false] {
            let spp = 8;
            let pixels: Vec<u32> = (0..50).map(|k| k * 7919 % 1000).collect();
            let mut fwd = PixelSampler::new(kind, 5, spp, scramble);
            let forward: Vec<Vec<f32>> =
                pixels.iter().flat_map(|&p| (0..spp).map(move |i| (p, i))).map(|(p, i)| draw(&mut fwd, p, i)).collect();
            // Reverse order on a sampler that was used for something else first, and on a
            // fresh one per thread.
            let mut rev = PixelSampler::new(kind, 5, spp, scramble);
            draw(&mut rev, 12345, 3);
            let n = forward.len();
            for (k, &(p, i)) in
                pixels.iter().flat_map(|&p| (0..spp).map(move |i| (p, i))).collect::<Vec<_>>().iter().rev().enumerate()
            {
                assert_eq!(draw(&mut rev, p, i), forward[n - 1 - k], "{kind} pixel {p} index {i}");
            }
            let threads: Vec<Vec<Vec<f32>>> = std::thread::scope(|sc| {
                let hs: Vec<_> = (0..2)
                    .map(|t| {
                        let pixels = &pixels;
                        sc.spawn(move || {
                            let mut s = PixelSampler::new(kind, 5, spp, scramble);
                            pixels
                                .iter()
                                .skip(t)
                                .step_by(2)
                                .flat_map(|&p| (0..spp).map(move |i| (p, i)))
                                .map(|(p, i)| draw(&mut s, p, i))
                                .collect()
                        })
                    })
                    .collect();
                hs.into_iter().map(|h| h.join().unwrap()).collect()
            });
            for (t, vals) in threads.iter().enumerate() {
                let expect: Vec<&Vec<f32>> = forward.chunks(spp as usize).skip(t).step_by(2).flatten().collect();
                assert_eq!(vals.iter().collect::<Vec<_>>(), expect, "{kind} thread {t}");
            }
        }
    }
}

#[test]
fn many_dimensions_and_indices_beyond_the_tables_stay_valid() {
    for &kind in SamplerKind::all() {
        let mut s = PixelSampler::new(kind, 1, 4, true);
        for index in [0u32, 3, 70_000, u32::MAX] {
            s.start(u32::MAX, index);
            for _ in 0..200 {
                let v = s.next_1d();
                let p = s.next_2d();
                assert!((0.0..1.0).contains(&v) && (0.0..1.0).contains(&p.x) && (0.0..1.0).contains(&p.y), "{kind}");
            }
            assert_eq!(s.dimension(), 600);
        }
    }
}

/// The 4-dimension cache must give exactly sobol_burley's per-dimension values, in any order of
/// 1D and 2D requests.
#[test]
fn sobol_cache_matches_per_dimension_values() {
    use embrace::sampling::{PixelSampler, Sampler, SamplerKind};
    let mut a = PixelSampler::new(SamplerKind::Sobol, 5, 64, true);
    let mut b = PixelSampler::new(SamplerKind::Sobol, 5, 64, true);
    for (pixel, index) in [(0u32, 0u32), (17, 3), (1000, 63)] {
        a.start(pixel, index);
        b.start(pixel, index);
        let mut from_pairs = Vec::new();
        for _ in 0..20 {
            let v = a.next_2d();
            from_pairs.extend([v.x, v.y]);
        }
        let singles: Vec<f32> = (0..40).map(|_| b.next_1d()).collect();
        assert_eq!(from_pairs, singles);
        // Interleaved 1D/2D requests cross dimension-set boundaries at odd positions.
        a.start(pixel, index);
        let mut mixed = vec![a.next_1d()];
        for _ in 0..19 {
            let v = a.next_2d();
            mixed.extend([v.x, v.y]);
        }
        mixed.push(a.next_1d());
        assert_eq!(mixed, singles);
    }
}
