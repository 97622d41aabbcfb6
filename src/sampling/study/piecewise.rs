//! The piecewise-constant continuous density on [0,1) of a discrete distribution: the 1D case
//! of what the renderer does in 2D for environment maps (its chi-square test is in
//! `tests/sampling_chi2.rs`).

use crate::error::Result;
use crate::sampling::distribution::{point_in_cell, Distribution1D};

/// Piecewise-constant density on [0,1) with n equal bins: p(x) = n·P(⌊n x⌋).
#[derive(Clone, Debug)]
pub struct PiecewiseConstant1D {
    dist: Distribution1D,
}

impl PiecewiseConstant1D {
    /// Density ∝ the step function of `weights`; errors as [`Distribution1D::new`].
    pub fn new(weights: &[f32]) -> Result<Self> {
        Ok(PiecewiseConstant1D { dist: Distribution1D::new(weights)? })
    }

    /// The discrete distribution over bins.
    pub fn distribution(&self) -> &Distribution1D {
        &self.dist
    }

    /// Number of bins.
    pub fn len(&self) -> usize {
        self.dist.len()
    }

    /// Always false.
    pub fn is_empty(&self) -> bool {
        self.dist.is_empty()
    }

    /// x = (i + u')/n in bin i, pdf n·P(i) and the bin index i (inverse of the piecewise-linear CDF).
    pub fn sample(&self, u: f32) -> (f32, f32, usize) {
        let (i, p, ur) = self.dist.sample(u);
        let n = self.len();
        let x = point_in_cell(i, ur, n);
        (x, (p as f64 * n as f64) as f32, i)
    }

    /// p(x) = n·P(⌊n x⌋) for x ∈ [0,1), 0 outside.
    pub fn pdf(&self, x: f32) -> f32 {
        if !(0.0..1.0).contains(&x) {
            return 0.0;
        }
        let n = self.len();
        let i = ((x as f64 * n as f64) as usize).min(n - 1);
        (self.dist.pmf_f64(i) * n as f64) as f32
    }
}
