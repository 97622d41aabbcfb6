//! Branch-free f32 elementary functions for loops over a batch of paths: polynomial
//! approximations (SLEEF's minimax coefficients) with stated error bounds, straight-line code
//! without libm calls, so that a stage's loop over many paths can keep its pipeline full (and
//! the compiler may vectorise it).
//!
//! They replace f64 `atan2` and `sin_cos` calls where f32 accuracy is enough: texel look-ups of
//! lat-long maps (within 4·10⁻⁷ rad, far inside the margin that keeps samples off texel edges)
//! and directions inside a chosen texel or about a normal.

use std::f32::consts::{FRAC_PI_2, PI};

/// atan2(y, x), within 4·10⁻⁷ rad over the whole range (NaN for NaN): the argument reduced to
/// [0, 1] by swapping and reflecting, then SLEEF's polynomial for atan there.
#[inline]
pub fn atan2(y: f32, x: f32) -> f32 {
    let (ax, ay) = (x.abs(), y.abs());
    let swap = ay > ax;
    let (num, den) = if swap { (ax, ay) } else { (ay, ax) };
    let s = if den > 0.0 { num / den } else { 0.0 };
    let t = s * s;
    let mut p = 0.002_823_639_f32;
    p = p * t - 0.015_956_903;
    p = p * t + 0.042_504_99;
    p = p * t - 0.074_890_09;
    p = p * t + 0.106_347_93;
    p = p * t - 0.142_027_36;
    p = p * t + 0.199_926_96;
    p = p * t - 0.333_331_02;
    let mut r = s + s * (t * p);
    r = if swap { FRAC_PI_2 - r } else { r };
    r = if x < 0.0 { PI - r } else { r };
    let r = r.copysign(y);
    if (ax + ay).is_nan() {
        f32::NAN
    } else {
        r
    }
}

/// (sin x, cos x) for |x| ≤ 4π, within 4·10⁻⁷ (3 ulp of 1; measured over that range): x reduced by a multiple of π/2 (two-part
/// constant, Cody–Waite), then SLEEF's polynomials on [−π/4, π/4] and the quadrant's swap and
/// signs by selects.
#[inline]
pub fn sin_cos(x: f32) -> (f32, f32) {
    const PI_A: f32 = 1.570_796_4; // π/2 rounded to f32
    const PI_B: f32 = -4.371_139e-8; // π/2 − PI_A
    let k = (x * std::f32::consts::FRAC_2_PI).round();
    let r = (x - k * PI_A) - k * PI_B;
    let s = r * r;
    let mut ps = -0.000_195_169_28_f32;
    ps = ps * s + 0.008_332_157_5;
    ps = ps * s - 0.166_666_54;
    let sin = r + r * s * ps;
    let mut pc = -2.718_118_4e-7_f32;
    pc = pc * s + 2.479_904_5e-5;
    pc = pc * s - 0.001_388_887_9;
    pc = pc * s + 0.041_666_664;
    pc = pc * s - 0.5;
    let cos = 1.0 + s * pc;
    let q = (k as i32) & 3;
    let (sn, cs) = if q & 1 == 1 { (cos, -sin) } else { (sin, cos) };
    if q & 2 == 2 {
        (-sn, -cs)
    } else {
        (sn, cs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::xorshift::XorShift64;

    #[test]
    fn atan2_is_within_4e_7_rad() {
        let mut rng = XorShift64::new(0xa7a2);
        let mut worst = 0f64;
        for i in 0..400_000 {
            let (y, x) = if i < 1000 {
                // The axes, the diagonals and the neighbourhood of ±π.
                let a = (i as f64 / 1000.0 * 2.0 - 1.0) * std::f64::consts::PI;
                (a.sin() as f32, a.cos() as f32)
            } else {
                let s = if i % 3 == 0 { 1e-6 } else { 1.0 };
                ((rng.next_f64() * 2.0 - 1.0) as f32 * s, (rng.next_f64() * 2.0 - 1.0) as f32)
            };
            let exact = (y as f64).atan2(x as f64);
            // Angles near ±π are the same direction: compare on the circle.
            let mut e = (atan2(y, x) as f64 - exact).abs();
            e = e.min(2.0 * std::f64::consts::PI - e);
            worst = worst.max(e);
        }
        assert!(worst < 4e-7, "worst error {worst:e} rad");
        assert_eq!(atan2(0.0, 1.0), 0.0);
        assert_eq!(atan2(0.0, 0.0), 0.0);
        assert!(atan2(f32::NAN, 1.0).is_nan() && atan2(1.0, f32::NAN).is_nan());
    }

    #[test]
    fn sin_cos_is_within_4e_7() {
        let mut worst = 0f64;
        for i in 0..=1_000_000 {
            let x = (i as f64 / 1_000_000.0 * 4.0 - 2.0) * std::f64::consts::TAU;
            let (s, c) = sin_cos(x as f32);
            let xf = x as f32 as f64;
            worst = worst.max((s as f64 - xf.sin()).abs()).max((c as f64 - xf.cos()).abs());
        }
        assert!(worst < 4e-7, "worst error {worst:e}");
    }
}
