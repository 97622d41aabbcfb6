//! The Ziggurat method (Marsaglia and Tsang 2000), the lecture's "smart rejection sampling": the
//! region under a decreasing density is covered by N stacked rectangles of equal area, so a
//! proposal is a uniform layer and a uniform x in it, and most proposals fall where the layer
//! lies wholly under the curve and are accepted without evaluating the density at all.
//!
//! Shown beside the transformation method and plain rejection for the same distribution — the
//! density of t = cos α under a Phong lobe, p(t) = (n+1) tⁿ on [0,1], which the renderer samples
//! by inverting its CDF, t = u^(1/(n+1)) ([`super::PowerDensity`]). Plain rejection in the box
//! [0,1]×[0, n+1] accepts 1/(n+1) of its proposals; the ziggurat of 128 layers over
//! x = 1 − t (decreasing, (1−x)ⁿ) accepts about 98 % and rarely evaluates (1−x)ⁿ (its
//! base layer's tail, about 1/128 of the mass, by the tail's own inverse CDF).
//! `cargo bench --bench sampling` prints the acceptance rates and times the three
//! (`cos_power/...`); `tests/sampling_estimators.rs` checks each against the pdf by chi-square.

use rand_core::RngCore;

use crate::error::{Error, Result};

/// A density on [0, `end`] that decreases from its mode at 0 (unnormalised), with what the
/// ziggurat's construction needs of it.
pub trait Decreasing {
    /// f(x), decreasing on [0, end].
    fn f(&self, x: f64) -> f64;
    /// f⁻¹(y) for y in [f(end), f(0)].
    fn inverse(&self, y: f64) -> f64;
    /// ∫ₓ^end f.
    fn tail(&self, x: f64) -> f64;
    /// A sample of f restricted to [r, end] from one uniform u ∈ [0,1): the base layer's tail,
    /// drawn by a method of its own, as Marsaglia and Tsang draw the normal's.
    fn sample_tail(&self, r: f64, u: f64) -> f64;
    /// The end of the support.
    fn end(&self) -> f64;
}

/// (1 − x)ⁿ on [0, 1]: the density of 1 − cos α under a cos^n α Phong lobe (n > 0).
#[derive(Clone, Copy, Debug)]
pub struct OneMinusPower {
    n: f64,
}

impl OneMinusPower {
    /// Exponent n > 0 (finite), else an input error.
    pub fn new(n: f64) -> Result<Self> {
        if n.is_finite() && n > 0.0 {
            Ok(OneMinusPower { n })
        } else {
            Err(Error::input(format!("ziggurat of (1 − x)^{n}: the exponent must be > 0")))
        }
    }
}

impl Decreasing for OneMinusPower {
    fn f(&self, x: f64) -> f64 {
        (1.0 - x).max(0.0).powf(self.n)
    }
    fn inverse(&self, y: f64) -> f64 {
        1.0 - y.clamp(0.0, 1.0).powf(1.0 / self.n)
    }
    fn tail(&self, x: f64) -> f64 {
        (1.0 - x).max(0.0).powf(self.n + 1.0) / (self.n + 1.0)
    }
    /// The tail's inverse CDF: 1 − (1 − r)·u^(1/(n+1)).
    fn sample_tail(&self, r: f64, u: f64) -> f64 {
        1.0 - (1.0 - r) * u.powf(1.0 / (self.n + 1.0))
    }
    fn end(&self) -> f64 {
        1.0
    }
}

/// The layers of a ziggurat over a [`Decreasing`] density: layer 0 is the base (the rectangle
/// [0, r] × [0, f(r)] and the tail beyond r, of virtual width x₀ = V/f(r)); layer i ≥ 1 is the
/// rectangle [0, xᵢ] × [f(xᵢ), yᵢ₊₁] of area V, the top one reaching at least f(0). Proposals
/// above the curve are rejected, so the samples are exact up to the rounding of the layers'
/// edges (about 10⁻¹⁶).
#[derive(Clone, Debug)]
pub struct Ziggurat<D> {
    density: D,
    /// x₀ (virtual base width), x₁ = r, …, x_{N−1}, x_N = 0.
    x: Vec<f64>,
    /// y₀ = 0, yᵢ = f(xᵢ), y_N ≥ f(0) the top layer's (virtual) top.
    y: Vec<f64>,
}

/// How `n` layers of equal area stack up under a curve.
enum Stack {
    /// They reach the top before the last layer: the common area is too large.
    Early,
    /// The last layer does not reach the top: the common area is too small.
    Late,
    /// The last one reaches it: the layers' (x, y).
    Fits(Vec<f64>, Vec<f64>),
}

/// Most layers a ziggurat takes (a power of two: the layer is drawn from the low bits).
pub const MAX_LAYERS: usize = 1024;

impl<D: Decreasing> Ziggurat<D> {
    /// The ziggurat of `layers` (a power of two, 2 to [`MAX_LAYERS`]) over `density`: r is
    /// bisected so that exactly `layers` rectangles of equal area reach the top.
    pub fn new(density: D, layers: usize) -> Result<Self> {
        if !(2..=MAX_LAYERS).contains(&layers) || !layers.is_power_of_two() {
            return Err(Error::input(format!("ziggurat: {layers} layers (need a power of two in 2..={MAX_LAYERS})")));
        }
        // Small r: a large common area, so the layers reach the top too early; large r: a small
        // one, so they do not reach it. Between, the largest r whose last layer reaches f(0)
        // wastes the least above the curve.
        let (mut lo, mut hi) = (0.0, density.end());
        let mut best = None;
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            match Self::layers_at(&density, mid, layers) {
                Stack::Early => lo = mid,
                Stack::Late => hi = mid,
                Stack::Fits(x, y) => {
                    lo = mid;
                    best = Some((x, y));
                }
            }
            if hi - lo <= f64::EPSILON * hi {
                break;
            }
        }
        let (x, y) = best.ok_or_else(|| Error::internal("ziggurat: no base width gives the layers"))?;
        Ok(Ziggurat { density, x, y })
    }

    /// The `n` layers of equal area with base corner r, if the last one (and only it) reaches f(0).
    fn layers_at(d: &D, r: f64, n: usize) -> Stack {
        let top = d.f(0.0);
        let y1 = d.f(r);
        if !(r > 0.0 && y1 > 0.0) {
            return Stack::Late;
        }
        let area = r * y1 + d.tail(r);
        let mut x = vec![area / y1, r];
        let mut y = vec![0.0, y1];
        for i in 1..n {
            let next = y[i] + area / x[i];
            if i + 1 == n {
                if next < top {
                    return Stack::Late;
                }
                x.push(0.0);
                y.push(next);
                return Stack::Fits(x, y);
            }
            if next >= top {
                return Stack::Early;
            }
            x.push(d.inverse(next));
            y.push(next);
        }
        Stack::Late
    }

    /// The number of layers.
    pub fn layers(&self) -> usize {
        self.x.len() - 1
    }

    /// One sample of the normalised density, and the proposals it took (≥ 1).
    pub fn sample(&self, rng: &mut impl RngCore) -> (f64, u32) {
        let mask = (self.layers() - 1) as u64;
        let mut tries = 0;
        loop {
            tries += 1;
            // One draw gives the layer (low bits) and the position (the top 53 bits).
            let bits = rng.next_u64();
            let i = (bits & mask) as usize;
            let x = self.x[i] * unit(bits);
            if x < self.x[i + 1] {
                return (x, tries);
            }
            if i == 0 {
                // The base's part beyond r stands for the tail.
                return (self.density.sample_tail(self.x[1], unit(rng.next_u64())), tries);
            }
            let y = self.y[i] + unit(rng.next_u64()) * (self.y[i + 1] - self.y[i]);
            if y < self.density.f(x) {
                return (x, tries);
            }
        }
    }
}

/// The top 53 bits as a uniform f64 in [0,1).
#[inline]
fn unit(bits: u64) -> f64 {
    (bits >> 11) as f64 * (1.0 / 9_007_199_254_740_992.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layers_have_equal_areas_and_cover_the_curve() {
        for n in [1.0, 10.0, 100.0] {
            let d = OneMinusPower::new(n).unwrap();
            let z = Ziggurat::new(d, 128).unwrap();
            let area = z.x[1] * z.y[1] + d.tail(z.x[1]);
            assert!((z.x[0] * z.y[1] - area).abs() <= 1e-12 * area);
            for i in 1..z.layers() {
                let a = z.x[i] * (z.y[i + 1] - z.y[i]);
                assert!((a - area).abs() <= 1e-9 * area, "n {n} layer {i}: {a} vs {area}");
            }
            assert!(z.y[z.layers()] >= d.f(0.0) && z.y[z.layers()] < d.f(0.0) * (1.0 + 1e-6), "n {n}");
        }
        assert!(Ziggurat::new(OneMinusPower::new(2.0).unwrap(), 100).is_err());
        assert!(OneMinusPower::new(0.0).is_err());
    }
}
