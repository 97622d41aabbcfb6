//! The 2D discrete and piecewise-constant distribution over a W×H table of weights (row y,
//! column x, row-major) that the renderer samples environment maps with: the lecture's option 2,
//! marginal then conditional ([`Distribution2D`]). Option 1, the flattened 1D pmf, is kept for
//! comparison in [`super::study::FlatDistribution2D`].

use super::distribution::{check_weights, clamp_unit, point_in_cell, Distribution1D, ONE_MINUS_EPSILON};
use crate::error::{Error, Result};
use glam::Vec2;

pub(crate) fn check_shape(weights: &[f32], width: usize, height: usize) -> Result<()> {
    if width == 0 || height == 0 {
        return Err(Error::input(format!("2D sampling distribution: size {width}x{height} is empty")));
    }
    match width.checked_mul(height) {
        Some(n) if n == weights.len() => Ok(()),
        _ => Err(Error::input(format!(
            "2D sampling distribution: {} weights for a {width}x{height} table",
            weights.len()
        ))),
    }
}

/// One cell drawn by [`Distribution2D::sample_discrete_many`]: (x, y), u re-scaled to [0,1)²
/// within it, and its probability P(x, y) in f64 (= [`Distribution2D::pmf_f64`], bit for bit).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellDraw {
    /// Column.
    pub x: u32,
    /// Row.
    pub y: u32,
    /// The uniforms re-scaled within the cell.
    pub s: Vec2,
    /// P(x, y).
    pub p: f64,
    /// The bisection's bracket length while the draw is under way.
    len: u32,
}

/// Bisection steps that bring every bracket of `draws` to length 1.
fn steps_for(draws: &[CellDraw]) -> u32 {
    draws.iter().map(|c| u32::BITS - (c.len.max(1) - 1).leading_zeros()).max().unwrap_or(0)
}

/// Bisection steps [`bisect`] takes over the whole batch before it finishes the wider
/// brackets one by one. Most brackets need one or two (a guide cell spans 4 CDF entries), but
/// the widest of a batch of 1024 under the courtyard map needed 9: stepping all of them that
/// often took twice the time (sphere_env: bisection 42 → 20 ms, the marginal 35 → 24 ms, of
/// 1.66 million draws).
const BATCH_STEPS: u32 = 2;

/// Steps every bracket of `draws` to length 1 with `step`: all of them together for the
/// first [`BATCH_STEPS`] steps, then each wider one on its own, rather than all of them as
/// often as the widest needs.
fn bisect(draws: &mut [CellDraw], mut step: impl FnMut(&mut CellDraw)) {
    for _ in 0..steps_for(draws).min(BATCH_STEPS) {
        draws.iter_mut().for_each(&mut step);
    }
    for c in draws.iter_mut() {
        while c.len > 1 {
            step(c);
        }
    }
}

/// p(x, y) = p(y)·p(x | y): the marginal over rows p(y) = Σₓ w(x,y)/Σw, then the conditional
/// within the row p(x | y) = w(x,y)/Σₓ w(x,y); each a [`Distribution1D`] inverted by bisection.
/// Build O(W·H), sampling O(log W + log H).
#[derive(Clone, Debug)]
pub struct Distribution2D {
    width: usize,
    height: usize,
    marginal: Distribution1D,
    conditional: Vec<Distribution1D>,
}

impl Distribution2D {
    /// Marginal and conditionals of the row-major `weights` (`width·height` of them). Rows of
    /// zeros are allowed (the marginal gives them probability 0); error on a wrong length,
    /// negative or non-finite weights, or an all-zero table.
    pub fn new(weights: &[f32], width: usize, height: usize) -> Result<Self> {
        check_shape(weights, width, height)?;
        check_weights(weights, false)?;
        let mut row_sums = Vec::with_capacity(height);
        let mut conditional = Vec::with_capacity(height);
        for row in weights.chunks_exact(width) {
            let sum: f64 = row.iter().map(|&w| w as f64).sum();
            row_sums.push(sum);
            conditional.push(Distribution1D::build(row.iter().map(|&w| w as f64), width, sum));
        }
        let total: f64 = row_sums.iter().sum();
        let marginal = Distribution1D::build(row_sums.into_iter(), height, total);
        Ok(Distribution2D { width, height, marginal, conditional })
    }

    /// Columns W.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Rows H.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Σ w(x, y).
    pub fn integral(&self) -> f64 {
        self.marginal.integral()
    }

    /// The marginal distribution over rows, p(y).
    pub fn marginal(&self) -> &Distribution1D {
        &self.marginal
    }

    /// The conditional distribution p(x | y) of row y; None for a row of zeros or y ≥ H.
    pub fn conditional(&self, y: usize) -> Option<&Distribution1D> {
        self.conditional.get(y).filter(|c| c.integral() > 0.0)
    }

    /// P(x, y) = p(y)·p(x | y) (0 out of range).
    pub fn pmf(&self, x: usize, y: usize) -> f32 {
        self.pmf_f64(x, y) as f32
    }

    /// [`Distribution2D::pmf`] in f64.
    pub fn pmf_f64(&self, x: usize, y: usize) -> f64 {
        if x >= self.width || y >= self.height {
            return 0.0;
        }
        let py = self.marginal.pmf_f64(y);
        if py <= 0.0 {
            0.0
        } else {
            py * self.conditional[y].pmf_f64(x)
        }
    }

    /// Row y from u.y by the marginal, column x from u.x by that row's conditional; returns
    /// ((x, y), P(x, y), u re-scaled to [0,1)² within the texel). Never returns a zero texel.
    pub fn sample_discrete(&self, u: Vec2) -> ((usize, usize), f32, Vec2) {
        let (y, py, uy) = self.marginal.sample_f64(clamp_unit(u.y) as f64);
        let (x, px, ux) = self.conditional[y].sample_f64(clamp_unit(u.x) as f64);
        ((x, y), (py * px) as f32, Vec2::new(ux as f32, uy as f32).min(Vec2::splat(ONE_MINUS_EPSILON)))
    }

    /// [`Distribution2D::sample_discrete`] of every `u` into `out[i]`. The rows of all are
    /// drawn first, then the columns, and each bisection level by level: every sample's step
    /// of a pass is independent of the others', so their loads (the marginal's in cache, the
    /// conditionals' mostly not) overlap instead of each sample's chain of dependent loads
    /// waiting on the one before. A step at bracket length 1 changes nothing, so the passes
    /// over the whole batch ([`bisect`]) give each sample the answer it gets alone.
    pub fn sample_discrete_many(&self, u: &[Vec2], out: &mut Vec<CellDraw>) {
        out.clear();
        let (m, uy) = (&self.marginal, |c: &CellDraw| clamp_unit(c.s.y) as f64);
        // While the row is drawn, y and len hold its bracket.
        out.extend(u.iter().map(|&s| {
            let (lo, len) = m.bracket(clamp_unit(s.y) as f64);
            CellDraw { x: 0, y: lo as u32, s, p: 0.0, len: len as u32 }
        }));
        bisect(out, |c| {
            let (lo, len) = m.step(c.y as usize, c.len as usize, uy(c));
            (c.y, c.len) = (lo as u32, len as u32);
        });
        for c in out.iter_mut() {
            let (y, py, uy) = m.finish(c.y as usize, uy(c));
            (c.y, c.p, c.s.y) = (y as u32, py, uy as f32);
        }
        // The columns: every sample's guide entry, then the CDF entries it points to (x and
        // len hold the guide's bounds in between), then the bisections.
        let ux = |c: &CellDraw| clamp_unit(c.s.x) as f64;
        for c in out.iter_mut() {
            let (lo, hi) = self.conditional[c.y as usize].guide_bracket(ux(c));
            (c.x, c.len) = (lo as u32, hi as u32);
        }
        for c in out.iter_mut() {
            let (lo, len) = self.conditional[c.y as usize].widen((c.x as usize, c.len as usize), ux(c));
            (c.x, c.len) = (lo as u32, len as u32);
        }
        bisect(out, |c| {
            let (lo, len) = self.conditional[c.y as usize].step(c.x as usize, c.len as usize, ux(c));
            (c.x, c.len) = (lo as u32, len as u32);
        });
        for c in out.iter_mut() {
            let (x, px, ux) = self.conditional[c.y as usize].finish(c.x as usize, ux(c));
            c.x = x as u32;
            c.p *= px;
            c.s = Vec2::new(ux as f32, c.s.y).min(Vec2::splat(ONE_MINUS_EPSILON));
        }
    }

    /// Continuous version on [0,1)²: uv = ((x + u'.x)/W, (y + u'.y)/H) with density
    /// p(uv) = W·H·P(x, y) with respect to area in uv.
    pub fn sample(&self, u: Vec2) -> (Vec2, f32) {
        let ((x, y), _, ur) = self.sample_discrete(u);
        let uv = Vec2::new(point_in_cell(x, ur.x, self.width), point_in_cell(y, ur.y, self.height));
        (uv, (self.pmf_f64(x, y) * area(self.width, self.height)) as f32)
    }

    /// Density of [`Distribution2D::sample`]: W·H·P(⌊u W⌋, ⌊v H⌋) in [0,1)², 0 outside.
    pub fn pdf(&self, uv: Vec2) -> f32 {
        cell_of(uv, self.width, self.height)
            .map_or(0.0, |(x, y)| (self.pmf_f64(x, y) * area(self.width, self.height)) as f32)
    }
}

/// The cell (⌊u W⌋, ⌊v H⌋) of a point of [0,1)² (rounding kept inside the grid); None outside.
pub(crate) fn cell_of(uv: Vec2, width: usize, height: usize) -> Option<(usize, usize)> {
    if !(0.0..1.0).contains(&uv.x) || !(0.0..1.0).contains(&uv.y) {
        return None;
    }
    let x = ((uv.x as f64 * width as f64) as usize).min(width - 1);
    let y = ((uv.y as f64 * height as f64) as usize).min(height - 1);
    Some((x, y))
}

/// W·H: the density of a cell per unit of its probability (cells have area 1/(W·H)).
pub(crate) fn area(width: usize, height: usize) -> f64 {
    width as f64 * height as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shape_and_weight_errors() {
        assert!(Distribution2D::new(&[1.0; 6], 2, 2).is_err());
        assert!(Distribution2D::new(&[], 0, 0).is_err());
        assert!(Distribution2D::new(&[0.0; 4], 2, 2).is_err());
        assert!(Distribution2D::new(&[1.0, f32::NAN, 1.0, 1.0], 2, 2).is_err());
        assert!(crate::sampling::study::FlatDistribution2D::new(&[1.0; 3], 2, 2).is_err());
        assert!(Distribution2D::new(&[1.0; 4], usize::MAX, 2).is_err());
    }

    /// Checks that `sample_discrete_many` of `u` gives what `sample_discrete` gives each u.
    fn assert_many_equals_one(d: &Distribution2D, u: &[Vec2]) {
        let mut many = Vec::new();
        d.sample_discrete_many(u, &mut many);
        assert_eq!(many.len(), u.len());
        for (u, c) in u.iter().zip(&many) {
            let ((x1, y1), _, ur1) = d.sample_discrete(*u);
            assert_eq!((c.x as usize, c.y as usize, c.s), (x1, y1, ur1), "{u}");
            assert_eq!(c.p.to_bits(), d.pmf_f64(x1, y1).to_bits(), "{u}");
        }
    }

    #[test]
    fn many_at_once_equals_one_at_a_time() {
        let w: Vec<f32> = (0..35).map(|i| ((i * 7919) % 13) as f32 * (i % 4) as f32).collect();
        let d = Distribution2D::new(&w, 7, 5).unwrap();
        let u: Vec<Vec2> = (0..=900).map(|i| Vec2::new((i % 31) as f32 / 30.0, (i / 31) as f32 / 29.0)).collect();
        assert_many_equals_one(&d, &u);
    }

    #[test]
    fn many_at_once_equals_one_at_a_time_where_brackets_outlast_the_batch_steps() {
        // One bright column in every row and one bright row: the dim runs between share guide
        // cells, so their brackets need many more steps than the batch takes together.
        let (w, h) = (256, 64);
        let weights: Vec<f32> =
            (0..w * h).map(|i| if i / w == 17 { 1.0 } else { 1e-4 } * if i % w == 100 { 1e4 } else { 1.0 }).collect();
        let d = Distribution2D::new(&weights, w, h).unwrap();
        let mut rng = crate::sampling::xorshift::XorShift64::new(0x2d_d15c);
        let u: Vec<Vec2> = (0..4096).map(|_| Vec2::new(rng.next_f32(), rng.next_f32())).collect();
        // Only worth its name if both bisections leave some brackets to finish one by one.
        let widest = |dist: &Distribution1D, v: &dyn Fn(&Vec2) -> f32| {
            u.iter().map(|u| dist.bracket(clamp_unit(v(u)) as f64).1).max().unwrap_or(0)
        };
        assert!(widest(&d.marginal, &|u| u.y) > 1 << BATCH_STEPS);
        assert!(widest(&d.conditional[0], &|u| u.x) > 1 << BATCH_STEPS);
        assert_many_equals_one(&d, &u);
        // Batches of one and of a few, as the tail of a tile gives.
        for chunk in u.chunks(3).take(50) {
            assert_many_equals_one(&d, chunk);
        }
        assert_many_equals_one(&d, &[]);
    }

    #[test]
    fn zero_rows_and_texels_are_never_sampled() {
        #[rustfmt::skip]
        let w = [
            0.0, 0.0, 0.0,
            0.0, 2.0, 0.0,
            0.0, 0.0, 0.0,
            1.0, 0.0, 1.0,
        ];
        let d = Distribution2D::new(&w, 3, 4).unwrap();
        assert!(d.conditional(0).is_none() && d.conditional(1).is_some());
        assert_eq!(d.pmf(1, 1), 0.5);
        assert_eq!(d.pmf(0, 3), 0.25);
        for i in 0..=40 {
            for j in 0..=40 {
                let u = Vec2::new(i as f32 / 40.0, j as f32 / 40.0);
                let ((x, y), p, ur) = d.sample_discrete(u);
                assert!(w[y * 3 + x] > 0.0, "{u:?} -> {x},{y}");
                assert_eq!(p, d.pmf(x, y));
                assert!(ur.x < 1.0 && ur.y < 1.0 && ur.x >= 0.0 && ur.y >= 0.0);
                let (uv, pdf) = d.sample(u);
                assert!((d.pdf(uv) - pdf).abs() <= 1e-6 * pdf, "{uv:?}");
            }
        }
    }
}
