//! Walker's alias method in Vose's form: O(1) sampling of a discrete distribution, against the
//! renderer's CDF bisection. `cargo bench --bench sampling` times both (`sample/alias` against
//! `sample/cdf_bisection`, n = 16 to 2²⁰); `tests/sampling_chi2.rs` checks its samples.

use crate::error::Result;
use crate::sampling::distribution::{check_weights, clamp_unit};

/// Vose's alias table: O(1) sampling of P(i) ∝ wᵢ; bin i keeps i with probability qᵢ, else
/// returns `alias[i]`, and P(i) = `(qᵢ + Σ_{j: alias[j]=i} (1 − q_j)) / n`.
#[derive(Clone, Debug)]
pub struct AliasTable {
    bins: Vec<AliasBin>,
    pmf: Vec<f32>,
    total: f64,
}

#[derive(Clone, Copy, Debug)]
struct AliasBin {
    q: f32,
    alias: u32,
}

impl AliasTable {
    /// Alias table of `weights` (Vose 1991, built in f64, O(n)); errors as [`Distribution1D::new`].
    pub fn new(weights: &[f32]) -> Result<Self> {
        let total = check_weights(weights, false)?;
        let n = weights.len();
        let scaled: Vec<f64> = weights.iter().map(|&w| w as f64 / total * n as f64).collect();
        let mut bins = vec![AliasBin { q: 1.0, alias: 0 }; n];
        for (i, b) in bins.iter_mut().enumerate() {
            b.alias = i as u32;
        }
        let mut prob = scaled.clone();
        let mut small: Vec<u32> = Vec::new();
        let mut large: Vec<u32> = Vec::new();
        for (i, &p) in prob.iter().enumerate() {
            if p < 1.0 {
                small.push(i as u32);
            } else {
                large.push(i as u32);
            }
        }
        while let (Some(&s), Some(&l)) = (small.last(), large.last()) {
            small.pop();
            large.pop();
            bins[s as usize] = AliasBin { q: prob[s as usize] as f32, alias: l };
            prob[l as usize] -= 1.0 - prob[s as usize];
            if prob[l as usize] < 1.0 {
                small.push(l);
            } else {
                large.push(l);
            }
        }
        // What is left has probability 1 up to rounding; a leftover "small" bin with q ≈ 1
        // (round-off) keeps itself, which is what q = 1 with alias = self means.
        let heaviest = (0..n).fold(0, |m, i| if scaled[i] > scaled[m] { i } else { m }) as u32;
        for i in small.into_iter().chain(large) {
            bins[i as usize] = if scaled[i as usize] > 0.0 {
                AliasBin { q: 1.0, alias: i }
            } else {
                AliasBin { q: 0.0, alias: heaviest }
            };
        }
        // A zero-weight bin must never be returned: its q is exactly 0 here (0/total·n), and
        // `u' < q` is false for every u' ≥ 0.
        let pmf = weights.iter().map(|&w| (w as f64 / total) as f32).collect();
        Ok(AliasTable { bins, pmf, total })
    }

    /// Number of entries n.
    pub fn len(&self) -> usize {
        self.bins.len()
    }

    /// Always false.
    pub fn is_empty(&self) -> bool {
        self.bins.is_empty()
    }

    /// Σ wᵢ.
    pub fn total(&self) -> f64 {
        self.total
    }

    /// P(i) = wᵢ / Σw (0 out of range).
    pub fn pmf(&self, i: usize) -> f32 {
        self.pmf.get(i).copied().unwrap_or(0.0)
    }

    /// One uniform: bin ⌊u n⌋, then the fraction u n − ⌊u n⌋ against its threshold.
    /// The fraction has only 24 − log₂ n bits of an f32 u, so for n ≳ 10⁵ prefer
    /// [`AliasTable::sample_2d`].
    pub fn sample(&self, u: f32) -> (usize, f32) {
        let n = self.bins.len();
        let un = clamp_unit(u) as f64 * n as f64;
        let i = (un as usize).min(n - 1);
        let frac = (un - i as f64) as f32;
        self.pick(i, frac)
    }

    /// Two uniforms: bin ⌊u.0 n⌋, threshold test with u.1 (full precision for any n).
    pub fn sample_2d(&self, u0: f32, u1: f32) -> (usize, f32) {
        let n = self.bins.len();
        let i = ((clamp_unit(u0) as f64 * n as f64) as usize).min(n - 1);
        self.pick(i, clamp_unit(u1))
    }

    #[inline]
    fn pick(&self, i: usize, frac: f32) -> (usize, f32) {
        let b = self.bins[i];
        let j = if frac < b.q { i } else { b.alias as usize };
        (j, self.pmf[j])
    }
}
