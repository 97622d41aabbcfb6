//! The lecture's option 1 for a 2D distribution: the W×H pmf flattened into one 1D vector and
//! inverted by bisection. The same distribution as the renderer's marginal/conditional
//! [`crate::sampling::Distribution2D`] (`tests/sampling_chi2.rs` checks each against the other's
//! pmf); `cargo bench --bench sampling` times the two (`sample_2d/flat` against
//! `sample_2d/marginal_conditional`).

use glam::Vec2;

use crate::error::Result;
use crate::sampling::distribution::{clamp_unit, point_in_cell, Distribution1D};
use crate::sampling::distribution2d::{area, cell_of, check_shape};

/// The lecture's option 1: the W×H pmf as one 1D vector (index y·W + x) inverted by bisection.
/// Same distribution as [`Distribution2D`]; with one f32 uniform it resolves only 2⁻²⁴ of the
/// CDF, so it is meant for comparison, not for large maps.
#[derive(Clone, Debug)]
pub struct FlatDistribution2D {
    width: usize,
    height: usize,
    dist: Distribution1D,
}

impl FlatDistribution2D {
    /// Flattened CDF of the row-major `weights`; errors as [`Distribution2D::new`].
    pub fn new(weights: &[f32], width: usize, height: usize) -> Result<Self> {
        check_shape(weights, width, height)?;
        Ok(FlatDistribution2D { width, height, dist: Distribution1D::new(weights)? })
    }

    /// Columns W.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Rows H.
    pub fn height(&self) -> usize {
        self.height
    }

    /// P(x, y) = w(x,y)/Σw (0 out of range).
    pub fn pmf(&self, x: usize, y: usize) -> f32 {
        if x >= self.width || y >= self.height {
            return 0.0;
        }
        self.dist.pmf(y * self.width + x)
    }

    /// Index k = y·W + x from u.x by bisection; re-scaled u is (u.x within bin k, u.y), u.y
    /// being independent of the choice and so uniform within the texel.
    pub fn sample_discrete(&self, u: Vec2) -> ((usize, usize), f32, Vec2) {
        let (k, p, ur) = self.dist.sample(u.x);
        ((k % self.width, k / self.width), p, Vec2::new(ur, clamp_unit(u.y)))
    }

    /// Continuous version on [0,1)², density W·H·P(x, y), as [`Distribution2D::sample`].
    pub fn sample(&self, u: Vec2) -> (Vec2, f32) {
        let ((x, y), p, ur) = self.sample_discrete(u);
        let uv = Vec2::new(point_in_cell(x, ur.x, self.width), point_in_cell(y, ur.y, self.height));
        (uv, (p as f64 * area(self.width, self.height)) as f32)
    }

    /// Density W·H·P(⌊u W⌋, ⌊v H⌋) in [0,1)², 0 outside.
    pub fn pdf(&self, uv: Vec2) -> f32 {
        cell_of(uv, self.width, self.height)
            .map_or(0.0, |(x, y)| (self.pmf(x, y) as f64 * area(self.width, self.height)) as f32)
    }
}
