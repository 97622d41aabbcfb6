//! Where a direction falls in an image's grid of texels: the texel and the place inside it
//! ([`TexelPoint`]), and the clamps that keep a coordinate on the grid. Every mapping
//! (`latlong.rs`, `angular.rs`, `cube.rs`) reports its look-ups in these terms, and the
//! dispatch over mappings (`mapping.rs`) and the filters read them.

use crate::sampling::ONE_MINUS_EPSILON;

/// Where a direction falls in the image: its texel (column `x`, row `y`, as [`super::Mapping::texel`])
/// and its place inside it, (`fx`, `fy`) ∈ [0,1]² from the texel's top-left corner.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct TexelPoint {
    pub x: usize,
    pub y: usize,
    pub fx: f32,
    pub fy: f32,
}

impl TexelPoint {
    /// The point at texel coordinates (`px`, `py`) of a `w`×`h` grid: texel (floor, floor)
    /// clamped as [`floor_clamp`] does, the fractions clamped into [0,1].
    #[inline]
    pub(super) fn of(px: f64, py: f64, w: usize, h: usize) -> Self {
        let (x, y) = (floor_clamp(px, w), floor_clamp(py, h));
        let frac = |p: f64, c: usize| if p.is_nan() { 0.5 } else { (p - c as f64).clamp(0.0, 1.0) as f32 };
        TexelPoint { x, y, fx: frac(px, x), fy: frac(py, y) }
    }
}

/// floor(x) as an index clamped to [0, n−1] (n ≥ 1); NaN goes to 0.
#[inline]
fn floor_clamp(x: f64, n: usize) -> usize {
    if x.is_nan() || x <= 0.0 {
        0
    } else {
        // For x > 0 truncation is floor (and saturates): no libm call on baseline x86-64.
        (x as usize).min(n.saturating_sub(1))
    }
}

/// Clamp a coordinate into [0, 1) so that it floors into a texel of the image, not past the last.
pub(super) fn clamp01(x: f64) -> f32 {
    (x as f32).clamp(0.0, ONE_MINUS_EPSILON)
}
