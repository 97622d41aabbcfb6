//! The discrete 1D distribution the renderer samples environment maps with: a CDF inverted by
//! bisection from a guide table ([`Distribution1D`]), and the helpers every distribution shares.

use crate::error::{Error, Result};

/// Largest f32 below 1: uniforms are clamped to [0, ONE_MINUS_EPSILON].
pub const ONE_MINUS_EPSILON: f32 = 1.0 - f32::EPSILON / 2.0;

/// Clamp a uniform variate into [0, 1) (NaN → 0), so that u = 1 or rounding noise never
/// indexes past the table.
#[inline]
pub(crate) fn clamp_unit(u: f32) -> f32 {
    if u >= 0.0 {
        u.min(ONE_MINUS_EPSILON)
    } else {
        0.0
    }
}

/// (i + t)/n as an f32 that lies in cell i by the rule ⌊x·n⌋ = i that the pdfs use: f32
/// rounding of (i + t)/n can land on a neighbouring cell's edge, which would make pdf(sample)
/// disagree with the pdf that sample returned.
pub(crate) fn point_in_cell(i: usize, t: f32, n: usize) -> f32 {
    let cell = |x: f32| ((x as f64 * n as f64) as usize).min(n - 1);
    let mut x = (((i as f64 + t as f64) / n as f64) as f32).min(ONE_MINUS_EPSILON);
    while cell(x) > i && x > 0.0 {
        x = f32::from_bits(x.to_bits() - 1);
    }
    while cell(x) < i && x < ONE_MINUS_EPSILON {
        x = f32::from_bits(x.to_bits() + 1);
    }
    x
}

/// Checks weights and returns their sum in f64: each must be finite and ≥ 0, the sum > 0
/// (unless `allow_zero_sum`).
pub(crate) fn check_weights<T: Copy + Into<f64>>(weights: &[T], allow_zero_sum: bool) -> Result<f64> {
    if weights.is_empty() {
        return Err(Error::input("sampling distribution: no weights"));
    }
    if weights.len() >= u32::MAX as usize {
        return Err(Error::input(format!("sampling distribution: {} weights is too many", weights.len())));
    }
    let mut sum = 0.0f64;
    for (i, &w) in weights.iter().enumerate() {
        let w: f64 = w.into();
        if !w.is_finite() || w < 0.0 {
            return Err(Error::input(format!(
                "sampling distribution: weight {i} is {w} (weights must be finite and >= 0)"
            )));
        }
        sum += w;
    }
    if !sum.is_finite() {
        return Err(Error::input("sampling distribution: weights overflow"));
    }
    if sum <= 0.0 && !allow_zero_sum {
        return Err(Error::input("sampling distribution: all weights are zero (nothing to sample)"));
    }
    Ok(sum)
}

/// CDF entries per guide-table cell: a cell's bracket is then about half a 64-byte line of f64,
/// so a draw reads one line of the CDF. With 16 per cell (two lines, two more bisection steps)
/// the draws of a 1024×512 map's light samples took 14 % longer, for a guide table ¼ the size.
const GUIDE_SPAN: usize = 4;

/// Discrete distribution over 0..n with P(i) ∝ wᵢ, sampled by bisection on the CDF
/// `cdf[0] = 0`, `cdf[i] = Σ_{k<i} w_k / Σ w`, `cdf[n] = 1` (stored in f64: weights spanning 10⁸ over
/// 10⁶ entries keep their relative precision).
///
/// A guide table (Chen and Asau's cutpoint method) of G = ⌈n/4⌉ cells narrows each bisection to
/// the entries between `guide[⌊u·G⌋]` and `guide[⌊u·G⌋ + 1]` (about 4, one cache line): the
/// answer is the same index, with fewer cache misses than log₂ n steps over the whole CDF (the
/// rows of an environment map's table do not fit in cache; its guide tables do).
#[derive(Clone, Debug)]
pub struct Distribution1D {
    cdf: Vec<f64>,
    /// guide[k] = the largest i in 0..n with cdf[i] ≤ k/G, for k in 0..=G.
    guide: Vec<u32>,
    /// Bisection steps that finish every guide bracket (widened by two): a fixed count, so the
    /// loop's exit is always predicted right.
    steps: u32,
    total: f64,
}

impl Distribution1D {
    /// CDF of `weights`; error if empty, any weight is negative or non-finite, or all are zero.
    pub fn new(weights: &[f32]) -> Result<Self> {
        let total = check_weights(weights, false)?;
        Ok(Self::build(weights.iter().map(|&w| w as f64), weights.len(), total))
    }

    /// Same as [`Distribution1D::new`] from f64 weights.
    pub fn from_f64(weights: &[f64]) -> Result<Self> {
        let total = check_weights(weights, false)?;
        Ok(Self::build(weights.iter().copied(), weights.len(), total))
    }

    /// Distribution of already validated weights with sum `total`; `total == 0` gives a
    /// uniform CDF that callers must never sample (a zero row of a 2D table).
    pub(crate) fn build(weights: impl Iterator<Item = f64>, n: usize, total: f64) -> Self {
        let mut cdf = Vec::with_capacity(n + 1);
        cdf.push(0.0);
        if total > 0.0 {
            let mut acc = 0.0f64;
            for w in weights {
                acc += w;
                // Division by the same positive number is monotone, so the CDF stays sorted
                // and zero-weight bins get exactly equal neighbours.
                cdf.push(acc / total);
            }
        } else {
            cdf.extend((1..=n).map(|i| i as f64 / n as f64));
        }
        cdf[n] = 1.0;
        let cells = n.div_ceil(GUIDE_SPAN);
        let mut guide = Vec::with_capacity(cells + 1);
        let mut i = 0;
        for k in 0..=cells {
            let x = k as f64 / cells as f64;
            while i + 1 < n && cdf[i + 1] <= x {
                i += 1;
            }
            guide.push(i as u32);
        }
        let widest = guide.windows(2).map(|g| (g[1] - g[0]) as usize + 3).max().unwrap_or(1);
        let steps = usize::BITS - (widest - 1).leading_zeros();
        Distribution1D { cdf, guide, total, steps }
    }

    /// Number of entries n.
    pub fn len(&self) -> usize {
        self.cdf.len() - 1
    }

    /// Always false: a distribution has at least one entry.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Σ wᵢ, the unnormalised total (0 only for the internal zero rows of a 2D table).
    pub fn integral(&self) -> f64 {
        self.total
    }

    /// The normalised CDF, n + 1 values from 0 to 1.
    pub fn cdf(&self) -> &[f64] {
        &self.cdf
    }

    /// P(i) = `cdf[i+1] − cdf[i]` = wᵢ / Σw (0 out of range).
    pub fn pmf(&self, i: usize) -> f32 {
        self.pmf_f64(i) as f32
    }

    /// [`Distribution1D::pmf`] in f64.
    pub fn pmf_f64(&self, i: usize) -> f64 {
        if i < self.len() {
            self.cdf[i + 1] - self.cdf[i]
        } else {
            0.0
        }
    }

    /// Index i with `cdf[i] ≤ u < cdf[i+1]` (bisection), its probability, and u re-scaled to
    /// [0,1) within that bin: `(u − cdf[i]) / P(i)`. A bin with P(i) = 0 is never returned.
    pub fn sample(&self, u: f32) -> (usize, f32, f32) {
        let (i, p, ur) = self.sample_f64(clamp_unit(u) as f64);
        (i, p as f32, ur as f32)
    }

    /// [`Distribution1D::sample`] for an f64 uniform u ∈ [0,1).
    pub fn sample_f64(&self, u: f64) -> (usize, f64, f64) {
        let u = Self::clamp_f64(u);
        let (mut lo, mut len) = self.bracket(u);
        for _ in 0..self.steps {
            (lo, len) = self.step(lo, len, u);
        }
        // Only for a bracket widened more than the count allows for (never seen).
        while len > 1 {
            (lo, len) = self.step(lo, len, u);
        }
        self.finish(lo, u)
    }

    /// u clamped into [0, 1] (NaN → 0), as [`Distribution1D::sample_f64`] takes it.
    #[inline]
    pub(crate) fn clamp_f64(u: f64) -> f64 {
        if u >= 0.0 {
            u.min(1.0)
        } else {
            0.0
        }
    }

    /// The bisection's start for a clamped u: (lo, len) with cdf[lo] ≤ u < cdf[lo + len] (or
    /// lo + len = n), from the guide table. The answer, the largest i in 0..n with cdf[i] ≤ u,
    /// lies in lo..lo + len; because cdf[n] = 1 > u, equal neighbours (zero-weight bins) are
    /// always skipped to the last of the run.
    #[inline]
    pub(crate) fn bracket(&self, u: f64) -> (usize, usize) {
        self.widen(self.guide_bracket(u), u)
    }

    /// The guide table's part of [`Distribution1D::bracket`]: (guide[g], guide[g + 1] + 1) for
    /// u's cell g, not yet checked against the CDF. Apart so that a batch can load every
    /// sample's guide entry before any of the CDF entries they point to.
    #[inline]
    pub(crate) fn guide_bracket(&self, u: f64) -> (usize, usize) {
        let cells = self.guide.len() - 1;
        let g = ((u * cells as f64) as usize).min(cells - 1);
        (self.guide[g] as usize, self.guide[g + 1] as usize + 1)
    }

    /// The CDF's part of [`Distribution1D::bracket`]: u·G may round into the next guide cell,
    /// so the guide's (lo, hi) is widened until the bounds provably hold (at most a step or
    /// two); returns (lo, hi − lo).
    #[inline]
    pub(crate) fn widen(&self, (mut lo, mut hi): (usize, usize), u: f64) -> (usize, usize) {
        let n = self.len();
        while lo > 0 && self.cdf[lo] > u {
            lo -= 1;
        }
        while hi < n && self.cdf[hi] <= u {
            hi += 1;
        }
        (lo, hi - lo)
    }

    /// One bisection step of the bracket (lo, len): the answer stays in lo..lo + len. It is a
    /// select, not a branch (so a coin-flip comparison never flushes the pipeline), and at len
    /// = 1 it changes nothing, so a batch can step all its samples the same number of times.
    #[inline]
    pub(crate) fn step(&self, lo: usize, len: usize, u: f64) -> (usize, usize) {
        let half = len / 2;
        let mid = lo + half;
        (if self.cdf[mid] <= u { mid } else { lo }, len - half)
    }

    /// The sample of the bisection's answer `lo` for u: (i, P(i), u re-scaled within bin i).
    #[inline]
    pub(crate) fn finish(&self, lo: usize, u: f64) -> (usize, f64, f64) {
        let mut i = lo;
        let mut p = self.cdf[i + 1] - self.cdf[i];
        if p <= 0.0 {
            // Only reachable for u ≥ 1 (the caller passed an f64 1.0): take the last non-empty bin.
            while i > 0 && self.cdf[i + 1] - self.cdf[i] <= 0.0 {
                i -= 1;
            }
            p = self.cdf[i + 1] - self.cdf[i];
        }
        let ur = ((u - self.cdf[i]) / p).clamp(0.0, ONE_MINUS_EPSILON as f64);
        (i, p, ur)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::study::{AliasTable, PiecewiseConstant1D};

    #[test]
    fn bad_weights_are_errors() {
        for w in [vec![], vec![0.0, 0.0], vec![1.0, -1.0], vec![f32::NAN, 1.0], vec![f32::INFINITY]] {
            assert!(Distribution1D::new(&w).is_err(), "{w:?}");
            assert!(AliasTable::new(&w).is_err(), "{w:?}");
            assert!(PiecewiseConstant1D::new(&w).is_err(), "{w:?}");
        }
        let e = Distribution1D::new(&[0.0]).unwrap_err();
        assert!(matches!(e, Error::Input(_)));
    }

    #[test]
    fn zero_bins_are_never_chosen_even_at_cdf_steps() {
        let d = Distribution1D::new(&[0.0, 1.0, 0.0, 0.0, 3.0, 0.0]).unwrap();
        assert_eq!(d.cdf(), &[0.0, 0.0, 0.25, 0.25, 0.25, 1.0, 1.0]);
        for u in [0.0, 0.25, 0.2499999, 0.25000003, 0.5, ONE_MINUS_EPSILON, 1.0, 2.0, -1.0] {
            let (i, p, ur) = d.sample(u);
            assert!(i == 1 || i == 4, "u={u} -> {i}");
            assert_eq!(p, d.pmf(i));
            assert!((0.0..1.0).contains(&ur), "u={u} ur={ur}");
        }
        assert_eq!(d.sample(0.25).0, 4);
        assert_eq!(d.sample(0.0).0, 1);
        assert_eq!(d.sample(f32::NAN).0, 1);
        let a = AliasTable::new(&[0.0, 1.0, 0.0, 0.0, 3.0, 0.0]).unwrap();
        for k in 0..6000 {
            let u = k as f32 / 6000.0;
            let i = a.sample(u).0;
            assert!(i == 1 || i == 4);
            let j = a.sample_2d(u, 1.0 - u).0;
            assert!(j == 1 || j == 4);
        }
    }

    #[test]
    fn single_weight_and_wide_range() {
        let d = Distribution1D::new(&[5.0]).unwrap();
        assert_eq!(d.sample(0.7), (0, 1.0, 0.7));
        let mut w = vec![1e-8f32; 1000];
        w[500] = 1.0;
        let d = Distribution1D::new(&w).unwrap();
        let tiny = d.pmf(3) as f64;
        let want = 1e-8f32 as f64 / (1.0 + 999.0 * 1e-8f32 as f64);
        assert!((tiny - want).abs() < 1e-6 * want);
        assert!(((0..1000).map(|i| d.pmf_f64(i)).sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn piecewise_pdf_matches_sample() {
        let d = PiecewiseConstant1D::new(&[1.0, 0.0, 2.0, 5.0]).unwrap();
        for k in 0..100 {
            let (x, p, i) = d.sample(k as f32 / 100.0);
            assert_eq!(i, (x * 4.0) as usize);
            assert!((d.pdf(x) - p).abs() < 1e-6, "{x} {p}");
            assert!(p > 0.0);
        }
        assert_eq!(d.pdf(1.0), 0.0);
        // Where (i + u')/n rounds onto the next cell's edge in f32.
        let n = 1_000_000;
        for i in [0, 1, 333_333, 500_000, 999_998, 999_999] {
            for t in [0.0, 0.5, ONE_MINUS_EPSILON] {
                let x = point_in_cell(i, t, n);
                assert_eq!(((x as f64 * n as f64) as usize).min(n - 1), i, "{i} {t}");
            }
        }
        assert_eq!(d.pdf(-0.1), 0.0);
    }

    /// Plain bisection over the whole CDF: the answer the guide table must reproduce.
    fn full_bisection(d: &Distribution1D, u: f64) -> usize {
        let (mut lo, mut hi) = (0usize, d.len());
        while hi - lo > 1 {
            let mid = lo + (hi - lo) / 2;
            if d.cdf()[mid] <= u {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    }

    #[test]
    fn guide_table_finds_the_same_index_as_full_bisection() {
        // Runs of zero bins, one dominant bin spanning many guide cells, and tiny weights, so
        // that guide brackets are empty, wide and exact; u at every k/G, one ulp either side, and
        // at every CDF value itself.
        let mut w: Vec<f32> = (0..997).map(|i| if i % 7 < 3 { 0.0 } else { ((i * 37) % 101) as f32 }).collect();
        w[400] = 5e4;
        w[10] = 1e-9;
        for d in [Distribution1D::new(&w).unwrap(), Distribution1D::new(&[0.0, 2.0, 0.0]).unwrap()] {
            let n = d.len();
            let cells = d.guide.len() - 1;
            let mut us: Vec<f64> = Vec::new();
            for k in 0..=cells {
                let x = k as f64 / cells as f64;
                us.extend([x, f64::from_bits(x.to_bits().saturating_sub(1)), f64::from_bits(x.to_bits() + 1)]);
            }
            for &c in d.cdf() {
                us.extend([c, f64::from_bits(c.to_bits().saturating_sub(1)), f64::from_bits(c.to_bits() + 1)]);
            }
            us.extend((0..10_000).map(|k| k as f64 / 10_000.0));
            let mut checked = 0;
            for u in us.into_iter().filter(|u| (0.0..1.0).contains(u)) {
                let want = full_bisection(&d, u);
                let (i, p, _) = d.sample_f64(u);
                if d.pmf_f64(want) > 0.0 {
                    assert_eq!(i, want, "u={u}");
                    checked += 1;
                }
                assert!(p > 0.0 && p == d.pmf_f64(i), "u={u}");
            }
            assert!(checked > 2 * n, "{checked}");
        }
    }
}
