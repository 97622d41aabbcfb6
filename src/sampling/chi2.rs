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

use super::warp::Frame;
use glam::{Vec2, Vec3};
use rand_core::RngCore;
use rand_pcg::Pcg32;
use std::f64::consts::PI;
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

/// A spherical cap {ω : 1 − ω·pole ≤ max_one_minus_cos} binned in (φ, 1 − cos θ) around `pole`;
/// `max_one_minus_cos` = 2 is the whole sphere. Zooming onto a narrow lobe keeps its bins
/// populated.
#[derive(Clone, Copy, Debug)]
pub struct SphereCap {
    /// Axis of the cap (unit).
    pub pole: Vec3,
    /// Extent in 1 − cos θ, in (0, 2].
    pub max_one_minus_cos: f64,
}

impl SphereCap {
    /// The whole sphere around +Z.
    pub const FULL: SphereCap = SphereCap { pole: Vec3::Z, max_one_minus_cos: 2.0 };
    /// The hemisphere about +Z (z ≥ 0); samples below it are unbinned.
    pub const HEMISPHERE: SphereCap = SphereCap { pole: Vec3::Z, max_one_minus_cos: 1.0 };
}

/// The unit interval [0,1), binned in `resolution.0` equal bins.
#[derive(Clone, Copy, Debug)]
pub struct Interval;

/// The unit square [0,1)², binned in `resolution` = (x, y) equal bins.
#[derive(Clone, Copy, Debug)]
pub struct Square;

/// The indices 0..n, one bin each; an index ≥ n is an invalid sample.
#[derive(Clone, Copy, Debug)]
pub struct Discrete(pub usize);

/// A domain of samples: how one is binned and how a density integrates over each bin.
pub trait Domain {
    /// A sample.
    type Point: Copy;
    /// The number of bins at `resolution`.
    fn bins(&self, resolution: (usize, usize)) -> usize;
    /// The bin of `p`: Ok(Some(bin)), Ok(None) outside the binned region (a cap's outside),
    /// or Err(why) for an invalid sample (not finite, out of range).
    fn bin(&self, p: Self::Point, resolution: (usize, usize)) -> Result<Option<usize>, String>;
    /// ∫ pdf over each bin, in bin order, by composite Gauss–Legendre with `q` sub-intervals
    /// per bin and axis (a discrete domain: the pmf itself).
    fn bin_integrals(&self, pdf: &dyn Fn(Self::Point) -> f64, resolution: (usize, usize), q: usize) -> Vec<f64>;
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

/// 5-point Gauss–Legendre nodes on [−1, 1] and their weights.
const GL_NODES: [(f64, f64); 5] = [
    (0.0, 0.568_888_888_888_888_9),
    (-0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (-0.906_179_845_938_664, 0.236_926_885_056_189_1),
    (0.906_179_845_938_664, 0.236_926_885_056_189_1),
];

/// Nodes and weights of composite 5-point Gauss–Legendre with q sub-intervals on [a, b].
/// Gauss rather than Simpson because every node is interior: a density that jumps exactly
/// on a bin edge (a hemisphere's horizon, a texel boundary) is integrated without the edge
/// value leaking into the neighbouring bin, and it is exact for polynomials of degree 9.
fn gauss_rule(a: f64, b: f64, q: usize) -> impl Iterator<Item = (f64, f64)> {
    let q = q.max(1);
    let h = (b - a) / q as f64;
    (0..q).flat_map(move |k| {
        let mid = a + h * (k as f64 + 0.5);
        GL_NODES.iter().map(move |&(x, w)| (mid + 0.5 * h * x, 0.5 * h * w))
    })
}

/// ∫∫ f over [x0,x1]×[y0,y1] by the tensor Gauss rule with q sub-intervals per axis.
fn quad_2d(f: &mut impl FnMut(f64, f64) -> f64, x: (f64, f64), y: (f64, f64), q: usize) -> f64 {
    let mut sum = 0.0;
    for (yy, wy) in gauss_rule(y.0, y.1, q) {
        for (xx, wx) in gauss_rule(x.0, x.1, q) {
            sum += wx * wy * f(xx, yy);
        }
    }
    sum
}

/// Direction at (φ, t = 1 − cos θ) in the frame of `pole`; sin θ = sqrt(t(2 − t)) keeps
/// precision near the pole.
fn cap_direction(frame: &Frame, phi: f64, t: f64) -> Vec3 {
    let sin_t = (t * (2.0 - t)).max(0.0).sqrt();
    let (s, c) = phi.sin_cos();
    let local = Vec3::new((sin_t * c) as f32, (sin_t * s) as f32, (1.0 - t) as f32);
    frame.to_world(local)
}

/// (φ ∈ [0,2π), 1 − cos θ) of direction v about the frame's pole, None if v is not finite or 0.
fn cap_coords(frame: &Frame, v: Vec3) -> Option<(f64, f64)> {
    let l = frame.to_local(v);
    let (x, y, z) = (l.x as f64, l.y as f64, l.z as f64);
    let len = (x * x + y * y + z * z).sqrt();
    if !len.is_finite() || len == 0.0 {
        return None;
    }
    // 1 − z/len, computed as (x² + y²)/(len (len + z)) in the upper half to avoid cancellation.
    let t = if z > 0.0 { (x * x + y * y) / (len * (len + z)) } else { 1.0 - z / len };
    let mut phi = y.atan2(x);
    if phi < 0.0 {
        phi += 2.0 * PI;
    }
    Some((phi.min(2.0 * PI * (1.0 - 1e-16)), t))
}

impl Domain for SphereCap {
    type Point = Vec3;

    fn bins(&self, res: (usize, usize)) -> usize {
        res.0.max(1) * res.1.max(1)
    }

    fn bin(&self, v: Vec3, res: (usize, usize)) -> Result<Option<usize>, String> {
        let (nphi, nt) = (res.0.max(1), res.1.max(1));
        let frame = Frame::from_z(self.pole.normalize());
        let tmax = self.max_one_minus_cos.clamp(1e-300, 2.0);
        let (phi, t) = cap_coords(&frame, v).ok_or_else(|| format!("direction {v:?}"))?;
        if t > tmax || (t == tmax && tmax < 2.0) {
            return Ok(None);
        }
        let i = ((phi / (2.0 * PI) * nphi as f64) as usize).min(nphi - 1);
        let j = ((t / tmax * nt as f64) as usize).min(nt - 1);
        Ok(Some(j * nphi + i))
    }

    /// Bins in (φ, 1 − cos θ) about the pole, row-major (t rows, φ columns), of equal solid angle.
    fn bin_integrals(&self, pdf: &dyn Fn(Vec3) -> f64, res: (usize, usize), q: usize) -> Vec<f64> {
        let frame = Frame::from_z(self.pole.normalize());
        let (nphi, nt) = (res.0.max(1), res.1.max(1));
        let tmax = self.max_one_minus_cos.clamp(1e-300, 2.0);
        let mut out = Vec::with_capacity(nphi * nt);
        let mut f = |phi: f64, t: f64| pdf(cap_direction(&frame, phi, t));
        for j in 0..nt {
            let t = (tmax * j as f64 / nt as f64, tmax * (j + 1) as f64 / nt as f64);
            for i in 0..nphi {
                let p = (2.0 * PI * i as f64 / nphi as f64, 2.0 * PI * (i + 1) as f64 / nphi as f64);
                out.push(quad_2d(&mut f, p, t, q));
            }
        }
        out
    }
}

impl Domain for Interval {
    type Point = f32;

    fn bins(&self, res: (usize, usize)) -> usize {
        res.0.max(1)
    }

    fn bin(&self, x: f32, res: (usize, usize)) -> Result<Option<usize>, String> {
        let n = res.0.max(1);
        if !x.is_finite() {
            return Err(format!("x = {x}"));
        }
        if !(0.0..1.0).contains(&x) {
            return Ok(None);
        }
        Ok(Some(((x as f64 * n as f64) as usize).min(n - 1)))
    }

    fn bin_integrals(&self, pdf: &dyn Fn(f32) -> f64, res: (usize, usize), q: usize) -> Vec<f64> {
        let n = res.0.max(1);
        (0..n)
            .map(|i| {
                let (a, b) = (i as f64 / n as f64, (i + 1) as f64 / n as f64);
                gauss_rule(a, b, q).map(|(x, w)| w * pdf(x as f32)).sum::<f64>()
            })
            .collect()
    }
}

impl Domain for Square {
    type Point = Vec2;

    fn bins(&self, res: (usize, usize)) -> usize {
        res.0.max(1) * res.1.max(1)
    }

    fn bin(&self, p: Vec2, res: (usize, usize)) -> Result<Option<usize>, String> {
        let (nx, ny) = (res.0.max(1), res.1.max(1));
        if !p.is_finite() {
            return Err(format!("point {p:?}"));
        }
        if !(0.0..1.0).contains(&p.x) || !(0.0..1.0).contains(&p.y) {
            return Ok(None);
        }
        let i = ((p.x as f64 * nx as f64) as usize).min(nx - 1);
        let j = ((p.y as f64 * ny as f64) as usize).min(ny - 1);
        Ok(Some(j * nx + i))
    }

    fn bin_integrals(&self, pdf: &dyn Fn(Vec2) -> f64, res: (usize, usize), q: usize) -> Vec<f64> {
        let (nx, ny) = (res.0.max(1), res.1.max(1));
        let mut f = |x: f64, y: f64| pdf(Vec2::new(x as f32, y as f32));
        let mut out = Vec::with_capacity(nx * ny);
        for j in 0..ny {
            let y = (j as f64 / ny as f64, (j + 1) as f64 / ny as f64);
            for i in 0..nx {
                let x = (i as f64 / nx as f64, (i + 1) as f64 / nx as f64);
                out.push(quad_2d(&mut f, x, y, q));
            }
        }
        out
    }
}

impl Domain for Discrete {
    type Point = usize;

    fn bins(&self, _: (usize, usize)) -> usize {
        self.0
    }

    fn bin(&self, i: usize, _: (usize, usize)) -> Result<Option<usize>, String> {
        if i < self.0 {
            Ok(Some(i))
        } else {
            Err(format!("index {i} >= {}", self.0))
        }
    }

    fn bin_integrals(&self, pmf: &dyn Fn(usize) -> f64, _: (usize, usize), _: usize) -> Vec<f64> {
        (0..self.0).map(pmf).collect()
    }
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

/// Survival function of the χ² distribution: P(χ²_k ≥ x) = Q(k/2, x/2).
pub fn chi2_p_value(x: f64, dof: f64) -> f64 {
    regularized_gamma_q(0.5 * dof, 0.5 * x)
}

/// ln Γ(a) for a > 0: Stirling's series after shifting a ≥ 15 by Γ(a+1) = aΓ(a) (|error| < 10⁻¹⁴).
pub fn ln_gamma(a: f64) -> f64 {
    let mut shift = 0.0;
    let mut x = a;
    while x < 15.0 {
        shift -= x.ln();
        x += 1.0;
    }
    let inv = 1.0 / x;
    let inv2 = inv * inv;
    let series =
        inv * (1.0 / 12.0 - inv2 * (1.0 / 360.0 - inv2 * (1.0 / 1260.0 - inv2 * (1.0 / 1680.0 - inv2 / 1188.0))));
    shift + (x - 0.5) * x.ln() - x + 0.5 * (2.0 * PI).ln() + series
}

/// Regularised lower incomplete gamma P(a, x) = γ(a, x)/Γ(a).
pub fn regularized_gamma_p(a: f64, x: f64) -> f64 {
    if a.is_nan() || a <= 0.0 || x.is_nan() {
        return f64::NAN;
    }
    if x <= 0.0 {
        return 0.0;
    }
    if x < a + 1.0 {
        gamma_series(a, x)
    } else {
        1.0 - gamma_cf(a, x)
    }
}

/// Regularised upper incomplete gamma Q(a, x) = Γ(a, x)/Γ(a) = 1 − P(a, x), accurate in relative
/// terms for tiny Q (continued fraction) and for a up to ~10⁷.
pub fn regularized_gamma_q(a: f64, x: f64) -> f64 {
    if a.is_nan() || a <= 0.0 || x.is_nan() {
        return f64::NAN;
    }
    if x <= 0.0 {
        return 1.0;
    }
    if x == f64::INFINITY {
        return 0.0;
    }
    if x < a + 1.0 {
        1.0 - gamma_series(a, x)
    } else {
        gamma_cf(a, x)
    }
}

/// ln of the prefactor xᵃ e⁻ˣ / Γ(a) shared by the series and the continued fraction.
fn gamma_prefactor_ln(a: f64, x: f64) -> f64 {
    a * x.ln() - x - ln_gamma(a)
}

/// P(a, x) = xᵃe⁻ˣ/Γ(a) Σₖ xᵏ/(a(a+1)…(a+k)); converges in O(√a) terms near x ≈ a.
fn gamma_series(a: f64, x: f64) -> f64 {
    let mut ap = a;
    let mut del = 1.0 / a;
    let mut sum = del;
    for _ in 0..1_000_000 {
        ap += 1.0;
        del *= x / ap;
        sum += del;
        if del.abs() < sum.abs() * 1e-16 {
            break;
        }
    }
    (sum.ln() + gamma_prefactor_ln(a, x)).exp().min(1.0)
}

/// Q(a, x) by the Legendre continued fraction, modified Lentz evaluation (x ≥ a + 1).
fn gamma_cf(a: f64, x: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let mut b = x + 1.0 - a;
    let mut c = 1.0 / TINY;
    let mut d = 1.0 / b;
    let mut h = d;
    for i in 1..1_000_000 {
        let an = -(i as f64) * (i as f64 - a);
        b += 2.0;
        d = an * d + b;
        if d.abs() < TINY {
            d = TINY;
        }
        c = b + an / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() < 1e-16 {
            break;
        }
    }
    (h.ln() + gamma_prefactor_ln(a, x)).exp().min(1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[allow(clippy::excessive_precision)]
    fn p_values_match_reference() {
        // References from mpmath at 30 digits.
        let cases = [
            (3.841458820694124, 1.0, 0.0500000000000000574),
            (18.307038053275146, 10.0, 0.0500000000000000067),
            (200.0, 10.0, 1.6139305336977304790e-37),
            (10233.75, 10000.0, 0.0499992083855754070),
            (11000.0, 10000.0, 3.61832955809647927e-12),
            (9800.0, 10000.0, 0.922055043773486086),
            (0.5, 3.0, 0.918891411654675859),
            (1e-3, 1.0, 0.974772879369960388),
        ];
        for (x, k, want) in cases {
            let got = chi2_p_value(x, k);
            assert!((got - want).abs() <= 1e-9 * want, "x={x} k={k}: {got:e} vs {want:e}");
        }
        assert_eq!(chi2_p_value(0.0, 5.0), 1.0);
        assert!((ln_gamma(0.5) - PI.sqrt().ln()).abs() < 1e-14);
        assert!((ln_gamma(10.0) - 362880f64.ln()).abs() < 1e-13);
        assert!((regularized_gamma_p(2.0, 3.0) + regularized_gamma_q(2.0, 3.0) - 1.0).abs() < 1e-15);
    }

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
