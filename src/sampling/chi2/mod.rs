//! Chi-square goodness-of-fit tests of a sampling routine against its claimed density, in the
//! manner of Mitsuba 3's `ChiSquareTest` and pbrt's `chi2test`.
//!
//! N samples are histogrammed over a binned domain; the expected count of a bin is N times the
//! density integrated over it (composite 5-point Gauss–Legendre, `quadrature` sub-intervals
//! per bin and axis).
//! One extra category collects the samples that land in no bin — those the sampler reported as
//! weight zero (`None`) and those outside a zoomed domain — with expected count N − Σ expected,
//! so a density that integrates to less than 1 is tested correctly. Categories expected to hold
//! fewer than `min_expected` samples are pooled. The test passes when the p-value exceeds the
//! Šidák-corrected level 1 − (1 − α)^(1/num_tests).
//!
//! As Mitsuba's `ChiSquareTest` takes a domain, [`test`] takes a [`Domain`]: [`Interval`] [0,1),
//! [`Square`] [0,1)², a [`SphereCap`] (the whole sphere [`SphereCap::FULL`], the upper
//! hemisphere [`SphereCap::HEMISPHERE`], or a cap zoomed onto a narrow lobe) and [`Discrete`]
//! 0..n; a domain says how a sample is binned and integrates a density over each bin.
//!
//! Samplers receive three uniforms as a [`Vec3`]: `u.x` for a discrete choice (a BSDF lobe),
//! `(u.y, u.z)` as the 2D point. For example, for a BSDF:
//! ```ignore
//! let r = chi2::test(
//!     &SphereCap::FULL,
//!     |u| bsdf.sample(wo, u.x, Vec2::new(u.y, u.z)).map(|s| s.wi),
//!     |wi| bsdf.pdf(wo, wi),
//!     &ChiSquareConfig { seed: 7, num_tests: 12, ..Default::default() },
//! );
//! assert!(r.passed, "{r}");
//! ```

mod domain;
mod gamma;

pub use domain::{Discrete, Domain, Interval, SphereCap, Square};
pub use gamma::{chi2_p_value, ln_gamma, regularized_gamma_p, regularized_gamma_q};

use glam::Vec3;
use rand_core::RngCore;
use rand_pcg::Pcg32;
use std::fmt;

/// Settings shared by all the tests; `Default` is 500 000 samples, 48×24 bins, α = 10⁻³,
/// one test, pooling below 5 expected samples, 2×5 Gauss–Legendre nodes per bin and axis.
#[derive(Clone, Debug)]
pub struct ChiSquareConfig {
    /// Number of samples N drawn (including those of weight zero).
    pub samples: usize,
    /// Seed of the PCG32 stream that feeds the sampler its uniforms.
    pub seed: u64,
    /// Bins: (φ, 1 − cos θ) on a sphere cap, (x, y) on [0,1)², (x, unused) on [0,1).
    pub resolution: (usize, usize),
    /// Family-wise significance level α.
    pub alpha: f64,
    /// Number of tests in the family; the level per test is 1 − (1 − α)^(1/num_tests).
    pub num_tests: usize,
    /// Categories with fewer expected samples than this are pooled into one.
    pub min_expected: f64,
    /// Gauss–Legendre sub-intervals (of 5 nodes) per bin along each axis.
    pub quadrature: usize,
}

impl Default for ChiSquareConfig {
    fn default() -> Self {
        ChiSquareConfig {
            samples: 500_000,
            seed: 0x5eed,
            resolution: (48, 24),
            alpha: 1e-3,
            num_tests: 1,
            min_expected: 5.0,
            quadrature: 2,
        }
    }
}

/// Outcome of a test; `Display` prints a one-line summary for assertion messages.
#[derive(Clone, Debug)]
pub struct ChiSquareResult {
    /// Σ (observed − expected)² / expected over the pooled categories.
    pub statistic: f64,
    /// Degrees of freedom: categories after pooling − 1.
    pub dof: usize,
    /// P(χ²_dof ≥ statistic).
    pub p_value: f64,
    /// Per-test significance level the p-value is compared against.
    pub threshold: f64,
    /// p_value > threshold and no sample fell where the density is zero.
    pub passed: bool,
    /// Samples drawn.
    pub samples: usize,
    /// Samples that landed in no bin (weight zero, or outside the binned domain).
    pub unbinned: usize,
    /// Σ expected / N: the density's integral over the binned domain.
    pub pdf_integral: f64,
    /// Why the test failed outright (samples where the pdf is 0, non-finite samples, ...).
    pub reason: Option<String>,
}

impl fmt::Display for ChiSquareResult {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "chi2 {}: statistic {:.2}, dof {}, p = {:.3e} (threshold {:.3e}), N = {}, unbinned {}, pdf integral {:.6}",
            if self.passed { "passed" } else { "FAILED" },
            self.statistic,
            self.dof,
            self.p_value,
            self.threshold,
            self.samples,
            self.unbinned,
            self.pdf_integral
        )?;
        if let Some(r) = &self.reason {
            write!(f, "; {r}")?;
        }
        Ok(())
    }
}

/// Uniform f32 in [0,1) from the top 24 bits of a PCG32 output.
#[inline]
fn uniform(rng: &mut Pcg32) -> f32 {
    (rng.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0)
}

fn rng_for(seed: u64) -> Pcg32 {
    Pcg32::new(seed ^ 0xcafe_f00d_d15e_a5e5, 0x0a02_bdbf_7bb3_c0a7 ^ seed.rotate_left(17))
}

#[inline]
fn uniform3(rng: &mut Pcg32) -> Vec3 {
    Vec3::new(uniform(rng), uniform(rng), uniform(rng))
}

/// ∫ pdf over `domain` (Σ over its bins at `resolution`, 2×5 Gauss–Legendre nodes per bin and
/// axis): 1 for a normalised density.
pub fn integrate<D: Domain, R: Into<f64>>(domain: &D, pdf: impl Fn(D::Point) -> R, resolution: (usize, usize)) -> f64 {
    domain.bin_integrals(&|p| pdf(p).into(), resolution, 2).iter().sum()
}

/// Draws N samples into `bins` categories; `bin_of` maps a sample to Some(bin), None (no bin),
/// or Err(reason) for an invalid sample.
fn histogram<T>(
    cfg: &ChiSquareConfig,
    bins: usize,
    mut sample: impl FnMut(Vec3) -> Option<T>,
    mut bin_of: impl FnMut(T) -> Result<Option<usize>, String>,
) -> (Vec<f64>, usize, Option<String>) {
    let mut rng = rng_for(cfg.seed);
    let mut counts = vec![0.0f64; bins];
    let mut unbinned = 0usize;
    let mut invalid: Option<String> = None;
    let mut n_invalid = 0usize;
    for _ in 0..cfg.samples {
        match sample(uniform3(&mut rng)) {
            None => unbinned += 1,
            Some(s) => match bin_of(s) {
                Ok(Some(b)) => counts[b] += 1.0,
                Ok(None) => unbinned += 1,
                Err(e) => {
                    n_invalid += 1;
                    invalid.get_or_insert(e);
                }
            },
        }
    }
    let reason = invalid.map(|e| format!("{n_invalid} invalid samples, e.g. {e}"));
    (counts, unbinned, reason)
}

/// Chi-square test of `sample` (three uniforms → a point of `domain`, or None for a sample of
/// weight zero) against `pdf` (per unit measure of the domain: solid angle, length, area, or
/// the pmf), with `cfg.resolution` bins. Samples outside a zoomed domain join the unbinned
/// category, whose expected count is N(1 − ∫_domain pdf).
pub fn test<D: Domain, R: Into<f64>>(
    domain: &D,
    sample: impl FnMut(Vec3) -> Option<D::Point>,
    pdf: impl Fn(D::Point) -> R,
    cfg: &ChiSquareConfig,
) -> ChiSquareResult {
    let res = cfg.resolution;
    let (counts, unbinned, reason) = histogram(cfg, domain.bins(res), sample, |p| domain.bin(p, res));
    let expected = domain.bin_integrals(&|p| pdf(p).into(), res, cfg.quadrature);
    test_counts(&counts, &expected, unbinned, reason, cfg)
}

/// The test proper, for custom domains: `observed` counts per bin, `expected_fraction` the
/// density's mass per bin (summing to ≤ 1), `unbinned` samples that fell in no bin (their
/// expected count is N(1 − Σ expected_fraction)), N = Σ observed + unbinned.
pub fn test_counts(
    observed: &[f64],
    expected_fraction: &[f64],
    unbinned: usize,
    reason: Option<String>,
    cfg: &ChiSquareConfig,
) -> ChiSquareResult {
    let n_total = observed.iter().sum::<f64>() + unbinned as f64;
    let mass: f64 = expected_fraction.iter().sum();
    let threshold = -(f64::ln_1p(-cfg.alpha) / cfg.num_tests.max(1) as f64).exp_m1();
    let mut result = ChiSquareResult {
        statistic: 0.0,
        dof: 0,
        p_value: 0.0,
        threshold,
        passed: false,
        samples: n_total as usize,
        unbinned,
        pdf_integral: mass,
        reason,
    };
    if result.reason.is_some() {
        return result;
    }
    if !mass.is_finite() || expected_fraction.iter().any(|&e| e.is_nan() || e < 0.0) {
        result.reason = Some("the pdf is negative or not finite somewhere".into());
        return result;
    }
    // Counts below this are "zero" for the purpose of the outright failure: a sample where
    // the density vanishes is a defect no matter how the statistic comes out.
    let negligible = 1e-6;
    let mut cats: Vec<(f64, f64)> = Vec::with_capacity(observed.len() + 1);
    let mut stray = 0.0;
    for (&o, &e) in observed.iter().zip(expected_fraction) {
        let e = e * n_total;
        if e < negligible {
            stray += o;
        } else {
            cats.push((o, e));
        }
    }
    let e_res = ((1.0 - mass) * n_total).max(0.0);
    if e_res < negligible {
        stray += unbinned as f64;
    } else {
        cats.push((unbinned as f64, e_res));
    }
    if stray > 0.0 {
        result.reason = Some(format!(
            "{stray} samples where the pdf integrates to ~0 (unbinned {unbinned}, pdf integral {mass:.6})"
        ));
        return result;
    }
    cats.sort_by(|a, b| a.1.total_cmp(&b.1));
    let (mut pool_o, mut pool_e, mut pooled) = (0.0, 0.0, 0usize);
    let mut stat = 0.0;
    let mut k = 0usize;
    for &(o, e) in &cats {
        if e < cfg.min_expected || (pooled > 0 && pool_e < cfg.min_expected) {
            pool_o += o;
            pool_e += e;
            pooled += 1;
        } else {
            stat += (o - e) * (o - e) / e;
            k += 1;
        }
    }
    if pooled > 0 {
        stat += (pool_o - pool_e) * (pool_o - pool_e) / pool_e;
        k += 1;
    }
    if k < 2 {
        result.reason = Some("fewer than 2 categories after pooling: too few samples or bins".into());
        return result;
    }
    result.statistic = stat;
    result.dof = k - 1;
    result.p_value = chi2_p_value(stat, result.dof as f64);
    result.passed = result.p_value > threshold;
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pooling_and_outright_failures() {
        let cfg = ChiSquareConfig::default();
        // Perfect agreement passes with p = 1.
        let r = test_counts(&[50.0, 50.0], &[0.5, 0.5], 0, None, &cfg);
        assert!(r.passed && r.dof == 1 && r.statistic == 0.0, "{r}");
        // A sample in a zero-pdf bin fails outright.
        let r = test_counts(&[100.0, 1.0], &[1.0, 0.0], 0, None, &cfg);
        assert!(!r.passed && r.reason.is_some(), "{r}");
        // Unbinned samples while the pdf integrates to 1 fail outright.
        let r = test_counts(&[50.0, 49.0], &[0.5, 0.5], 1, None, &cfg);
        assert!(!r.passed, "{r}");
        // Unbinned samples are expected when the pdf integrates to < 1.
        let r = test_counts(&[250.0, 250.0], &[0.25, 0.25], 500, None, &cfg);
        assert!(r.passed && r.dof == 2, "{r}");
        // Small bins are pooled.
        let e = [0.002, 0.002, 0.002, 0.002, 0.496, 0.496];
        let r = test_counts(&[1.0, 3.0, 2.0, 2.0, 496.0, 496.0], &e, 0, None, &cfg);
        assert!(r.passed && r.dof == 2, "{r}");
        // Everything pooled into one category cannot be tested.
        let r = test_counts(&[1.0, 1.0, 1.0, 997.0], &[0.001, 0.001, 0.001, 0.997], 0, None, &cfg);
        assert!(!r.passed && r.dof == 0, "{r}");
        // Šidák threshold.
        let c = ChiSquareConfig { num_tests: 10, ..cfg };
        let r = test_counts(&[50.0, 50.0], &[0.5, 0.5], 0, None, &c);
        assert!((r.threshold - (1.0 - 0.999f64.powf(0.1))).abs() < 1e-15);
    }
}
