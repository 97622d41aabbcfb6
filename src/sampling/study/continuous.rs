//! Continuous 1D and 2D densities: the transformation method (closed-form inverse CDFs),
//! rejection sampling with its measured efficiency, and a tabulated 2D density sampled
//! marginal-then-conditional.

use crate::error::{Error, Result};
use crate::sampling::distribution::{clamp_unit, ONE_MINUS_EPSILON};
use crate::sampling::distribution2d::Distribution2D;
use glam::Vec2;
use rand_core::RngCore;

/// Exponential density p(x) = λ e^(−λx) on [0, ∞); inverse CDF x = −ln(1 − u)/λ.
#[derive(Clone, Copy, Debug)]
pub struct Exponential {
    lambda: f64,
}

impl Exponential {
    /// Rate λ > 0 (finite), else an input error.
    pub fn new(lambda: f32) -> Result<Self> {
        if lambda.is_finite() && lambda > 0.0 {
            Ok(Exponential { lambda: lambda as f64 })
        } else {
            Err(Error::input(format!("exponential rate {lambda} must be > 0")))
        }
    }

    /// x = −ln(1 − u)/λ and p(x).
    pub fn sample(&self, u: f32) -> (f32, f32) {
        let u = clamp_unit(u) as f64;
        let x = -(-u).ln_1p() / self.lambda;
        (x as f32, self.pdf(x as f32))
    }

    /// p(x) = λ e^(−λx) for x ≥ 0, else 0.
    pub fn pdf(&self, x: f32) -> f32 {
        if x >= 0.0 {
            (self.lambda * (-self.lambda * x as f64).exp()) as f32
        } else {
            0.0
        }
    }

    /// P(x) = 1 − e^(−λx) for x ≥ 0.
    pub fn cdf(&self, x: f32) -> f32 {
        if x > 0.0 {
            (-(-self.lambda * x as f64).exp_m1()) as f32
        } else {
            0.0
        }
    }
}

/// Power density p(x) = (k+1) x^k / (b^(k+1) − a^(k+1)) on [a, b], 0 ≤ a < b, k > −1
/// (k = −1 allowed for a > 0: p = 1/(x ln(b/a))); inverse CDF x = (a^(k+1) + u(b^(k+1) − a^(k+1)))^(1/(k+1)).
#[derive(Clone, Copy, Debug)]
pub struct PowerDensity {
    k: f64,
    a: f64,
    b: f64,
}

impl PowerDensity {
    /// Exponent k and interval [a, b]; error unless 0 ≤ a < b finite and k > −1 (or k = −1, a > 0).
    pub fn new(k: f32, a: f32, b: f32) -> Result<Self> {
        let ok_interval = a.is_finite() && b.is_finite() && a >= 0.0 && a < b;
        let ok_k = k.is_finite() && (k > -1.0 || (k == -1.0 && a > 0.0));
        if ok_interval && ok_k {
            Ok(PowerDensity { k: k as f64, a: a as f64, b: b as f64 })
        } else {
            Err(Error::input(format!("power density x^{k} on [{a}, {b}] is not normalisable")))
        }
    }

    /// Inverse CDF at u and the density there.
    pub fn sample(&self, u: f32) -> (f32, f32) {
        let u = clamp_unit(u) as f64;
        let x = if self.k == -1.0 {
            self.a * (self.b / self.a).powf(u)
        } else {
            let e = self.k + 1.0;
            let (ae, be) = (self.a.powf(e), self.b.powf(e));
            (ae + u * (be - ae)).powf(1.0 / e)
        };
        let x = x.clamp(self.a, self.b) as f32;
        (x, self.pdf(x))
    }

    /// p(x) on [a, b], 0 outside.
    pub fn pdf(&self, x: f32) -> f32 {
        let x = x as f64;
        if x < self.a || x > self.b {
            return 0.0;
        }
        if self.k == -1.0 {
            return (1.0 / (x * (self.b / self.a).ln())) as f32;
        }
        let e = self.k + 1.0;
        (e * x.powf(self.k) / (self.b.powf(e) - self.a.powf(e))) as f32
    }
}

/// Linear density on [a, b] from value f0 at a to f1 at b (f0, f1 ≥ 0, not both 0):
/// p(x) = ((1−t) f0 + t f1) · 2/((f0 + f1)(b − a)), t = (x − a)/(b − a); inverse CDF solves the
/// quadratic in the cancellation-free form t = u(f0+f1) / (f0 + sqrt(f0² + u(f1² − f0²))).
#[derive(Clone, Copy, Debug)]
pub struct LinearDensity {
    a: f64,
    b: f64,
    f0: f64,
    f1: f64,
}

impl LinearDensity {
    /// Error unless a < b finite and f0, f1 ≥ 0 finite with f0 + f1 > 0.
    pub fn new(a: f32, b: f32, f0: f32, f1: f32) -> Result<Self> {
        let ok = a.is_finite()
            && b.is_finite()
            && a < b
            && f0.is_finite()
            && f1.is_finite()
            && f0 >= 0.0
            && f1 >= 0.0
            && f0 + f1 > 0.0;
        if ok {
            Ok(LinearDensity { a: a as f64, b: b as f64, f0: f0 as f64, f1: f1 as f64 })
        } else {
            Err(Error::input(format!("linear density on [{a}, {b}] from {f0} to {f1} is invalid")))
        }
    }

    /// Inverse CDF at u and the density there.
    pub fn sample(&self, u: f32) -> (f32, f32) {
        let u = clamp_unit(u) as f64;
        let (f0, f1) = (self.f0, self.f1);
        let t = u * (f0 + f1) / (f0 + (f0 * f0 + u * (f1 * f1 - f0 * f0)).max(0.0).sqrt());
        let x = (self.a + t.clamp(0.0, 1.0) * (self.b - self.a)) as f32;
        (x, self.pdf(x))
    }

    /// p(x) on [a, b], 0 outside.
    pub fn pdf(&self, x: f32) -> f32 {
        let x = x as f64;
        if x < self.a || x > self.b {
            return 0.0;
        }
        let t = (x - self.a) / (self.b - self.a);
        (((1.0 - t) * self.f0 + t * self.f1) * 2.0 / ((self.f0 + self.f1) * (self.b - self.a))) as f32
    }
}

/// Tries after which [`rejection_sample`] gives up (efficiency below 10⁻⁶ is a bad bound).
pub const MAX_REJECTION_TRIES: u32 = 1_000_000;

#[inline]
fn unit(rng: &mut impl RngCore) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / 9_007_199_254_740_992.0)
}

fn check_box(a: f32, b: f32, max: f32) -> Result<()> {
    if a.is_finite() && b.is_finite() && a < b && max.is_finite() && max > 0.0 {
        Ok(())
    } else {
        Err(Error::input(format!("rejection sampling box [{a}, {b}] x [0, {max}] is empty or not finite")))
    }
}

/// The lecture's rejection sampling: x = a + (b − a)u₁, y = MAX·u₂, accept when pdf(x) > y.
/// Returns (x, tries); `pdf` may be unnormalised and must satisfy pdf ≤ max on [a, b].
/// Errors on an empty box or after [`MAX_REJECTION_TRIES`] rejections.
pub fn rejection_sample(
    pdf: impl Fn(f32) -> f32,
    a: f32,
    b: f32,
    max: f32,
    rng: &mut impl RngCore,
) -> Result<(f32, u32)> {
    check_box(a, b, max)?;
    for tries in 1..=MAX_REJECTION_TRIES {
        let x = (a as f64 + (b - a) as f64 * unit(rng)) as f32;
        let y = max as f64 * unit(rng);
        if pdf(x) as f64 > y {
            return Ok((x, tries));
        }
    }
    Err(Error::input(format!("rejection sampling accepted nothing in {MAX_REJECTION_TRIES} tries")))
}

/// Acceptance counts of rejection sampling: efficiency = accepted/tried, whose expectation is
/// ∫ₐᵇ pdf / (MAX (b − a)).
#[derive(Clone, Copy, Debug)]
pub struct RejectionEfficiency {
    /// Accepted proposals.
    pub accepted: u64,
    /// All proposals.
    pub tried: u64,
}

impl RejectionEfficiency {
    /// accepted / tried.
    pub fn efficiency(&self) -> f64 {
        self.accepted as f64 / self.tried.max(1) as f64
    }

    /// Binomial standard error sqrt(e(1 − e)/tried) of the efficiency.
    pub fn std_error(&self) -> f64 {
        let e = self.efficiency();
        (e * (1.0 - e) / self.tried.max(1) as f64).sqrt()
    }
}

/// Runs `tries` proposals of [`rejection_sample`]'s box and counts acceptances.
pub fn measure_rejection_efficiency(
    pdf: impl Fn(f32) -> f32,
    a: f32,
    b: f32,
    max: f32,
    tries: u64,
    rng: &mut impl RngCore,
) -> Result<RejectionEfficiency> {
    check_box(a, b, max)?;
    let mut accepted = 0;
    for _ in 0..tries {
        let x = (a as f64 + (b - a) as f64 * unit(rng)) as f32;
        if pdf(x) as f64 > max as f64 * unit(rng) {
            accepted += 1;
        }
    }
    Ok(RejectionEfficiency { accepted, tried: tries })
}

/// A tabulated density on the rectangle [x0, x1) × [y0, y1): constant on each of W×H cells,
/// sampled marginal-then-conditional through [`Distribution2D`]; p(x, y) = W·H·P(cell)/area.
#[derive(Clone, Debug)]
pub struct Tabulated2D {
    dist: Distribution2D,
    origin: Vec2,
    size: Vec2,
}

impl Tabulated2D {
    /// Row-major `values` (row y, column x) over `min`..`max`; errors as [`Distribution2D::new`]
    /// or on an empty rectangle.
    pub fn new(values: &[f32], width: usize, height: usize, min: Vec2, max: Vec2) -> Result<Self> {
        let size = max - min;
        if !(min.is_finite() && max.is_finite() && size.x > 0.0 && size.y > 0.0) {
            return Err(Error::input(format!("tabulated density over [{min}, {max}] is empty")));
        }
        Ok(Tabulated2D { dist: Distribution2D::new(values, width, height)?, origin: min, size })
    }

    /// Point and density (per unit area of the rectangle).
    pub fn sample(&self, u: Vec2) -> (Vec2, f32) {
        let (uv, p) = self.dist.sample(u);
        let area = self.size.x as f64 * self.size.y as f64;
        (self.origin + uv * self.size, (p as f64 / area) as f32)
    }

    /// Density at a point of the rectangle, 0 outside.
    pub fn pdf(&self, p: Vec2) -> f32 {
        let uv = (p - self.origin) / self.size;
        let area = self.size.x as f64 * self.size.y as f64;
        let uv = if uv.x == 1.0 || uv.y == 1.0 { uv.min(Vec2::splat(ONE_MINUS_EPSILON)) } else { uv };
        (self.dist.pdf(uv) as f64 / area) as f32
    }

    /// The underlying discrete distribution over cells.
    pub fn distribution(&self) -> &Distribution2D {
        &self.dist
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_pcg::Pcg32;

    #[test]
    fn bad_parameters_are_errors() {
        assert!(Exponential::new(0.0).is_err() && Exponential::new(f32::NAN).is_err());
        assert!(PowerDensity::new(-1.5, 0.0, 1.0).is_err());
        assert!(PowerDensity::new(-1.0, 0.0, 1.0).is_err());
        assert!(PowerDensity::new(2.0, 1.0, 1.0).is_err());
        assert!(LinearDensity::new(0.0, 1.0, 0.0, 0.0).is_err());
        let mut rng = Pcg32::new(1, 1);
        assert!(rejection_sample(|_| 1.0, 1.0, 0.0, 1.0, &mut rng).is_err());
        assert!(rejection_sample(|_| 0.0, 0.0, 1.0, 1.0, &mut rng).is_err());
        assert!(Tabulated2D::new(&[1.0], 1, 1, Vec2::ZERO, Vec2::new(0.0, 1.0)).is_err());
    }

    #[test]
    fn inverse_cdfs_invert_the_cdf() {
        let e = Exponential::new(2.5).unwrap();
        for k in 0..100 {
            let u = k as f32 / 100.0;
            let (x, p) = e.sample(u);
            assert!((e.cdf(x) - u).abs() < 1e-5 && (p - e.pdf(x)).abs() < 1e-5);
        }
        let pw = PowerDensity::new(3.0, 0.5, 2.0).unwrap();
        let lin = LinearDensity::new(-1.0, 3.0, 0.0, 2.0).unwrap();
        let (x, _) = pw.sample(0.5);
        // P(x) = (x⁴ − a⁴)/(b⁴ − a⁴) = 1/2.
        assert!(((x.powi(4) - 0.0625) / (16.0 - 0.0625) - 0.5).abs() < 1e-5);
        let (x, _) = lin.sample(0.25);
        // f0 = 0: P(x) = t² → t = 0.5.
        assert!((x - 1.0).abs() < 1e-5, "{x}");
    }
}
