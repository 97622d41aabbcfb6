//! Warps from the unit square [0,1)² to the sphere, hemisphere, Phong lobe and disk, with pdfs
//! with respect to solid angle (or area for the disk).
//!
//! Every direction-valued warp is expressed around +Z; [`Frame`] rotates it onto a normal or a
//! mirror direction.

use glam::{Vec2, Vec3};
use std::f32::consts::{FRAC_1_PI, FRAC_PI_4, PI};

/// 1 / (2π).
const INV_2PI: f32 = 0.5 * FRAC_1_PI;
/// 1 / (4π).
const INV_4PI: f32 = 0.25 * FRAC_1_PI;

/// Orthonormal basis (s, t, n) with s × t = n; `n` is the local +Z axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// Local +X in world space.
    pub s: Vec3,
    /// Local +Y in world space.
    pub t: Vec3,
    /// Local +Z in world space (the normal / lobe axis).
    pub n: Vec3,
}

impl Frame {
    /// Frame with n as +Z (Duff et al. 2017, "Building an orthonormal basis, revisited"):
    /// sign = ±1 from n.z, a = −1/(sign + n.z), b = n.x n.y a,
    /// s = (1 + sign n.x² a, sign b, −sign n.x), t = (b, sign + n.y² a, −n.y). `n` must be unit.
    pub fn from_z(n: Vec3) -> Frame {
        // copysign rather than signum-with-branch: the formula is continuous except on the
        // z = 0 plane crossing, and sign + n.z never gets close to 0 for unit n, so no NaN at
        // either pole (including -0.0, which takes the sign = −1 branch consistently).
        let sign = 1.0f32.copysign(n.z);
        let a = -1.0 / (sign + n.z);
        let b = n.x * n.y * a;
        let s = Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
        let t = Vec3::new(b, sign + n.y * n.y * a, -n.y);
        Frame { s, t, n }
    }

    /// World → local: (v·s, v·t, v·n).
    pub fn to_local(&self, v: Vec3) -> Vec3 {
        Vec3::new(v.dot(self.s), v.dot(self.t), v.dot(self.n))
    }

    /// Local → world: v.x s + v.y t + v.z n.
    pub fn to_world(&self, v: Vec3) -> Vec3 {
        self.s * v.x + self.t * v.y + self.n * v.z
    }
}

/// Unit vector from spherical coordinates around +Z: (sinθ cosφ, sinθ sinφ, cosθ).
#[inline]
fn spherical(sin_theta: f32, cos_theta: f32, phi: f32) -> Vec3 {
    let (sp, cp) = phi.sin_cos();
    Vec3::new(sin_theta * cp, sin_theta * sp, cos_theta)
}

/// Uniform direction on the sphere: z = 1 − 2u.y, φ = 2π u.x; pdf 1/(4π).
pub fn square_to_uniform_sphere(u: Vec2) -> Vec3 {
    let z = 1.0 - 2.0 * u.y;
    let r = (1.0 - z * z).max(0.0).sqrt();
    spherical(r, z, 2.0 * PI * u.x)
}

/// Pdf of [`square_to_uniform_sphere`]: 1/(4π) everywhere.
pub fn uniform_sphere_pdf() -> f32 {
    INV_4PI
}

/// Uniform direction on the +Z hemisphere: z = u.y, φ = 2π u.x; pdf 1/(2π).
pub fn square_to_uniform_hemisphere(u: Vec2) -> Vec3 {
    let z = u.y;
    let r = (1.0 - z * z).max(0.0).sqrt();
    spherical(r, z, 2.0 * PI * u.x)
}

/// Pdf of [`square_to_uniform_hemisphere`]: 1/(2π) for v.z ≥ 0, else 0.
pub fn uniform_hemisphere_pdf(v: Vec3) -> f32 {
    if v.z >= 0.0 {
        INV_2PI
    } else {
        0.0
    }
}

/// Cosine-weighted direction on the +Z hemisphere (the lecture's sampleDiffuse):
/// cosθ = sqrt(u.y), sinθ = sqrt(1 − u.y), φ = 2π u.x.
pub fn square_to_cosine_hemisphere(u: Vec2) -> Vec3 {
    let cos_theta = u.y.max(0.0).sqrt();
    let sin_theta = (1.0 - u.y).max(0.0).sqrt();
    spherical(sin_theta, cos_theta, 2.0 * PI * u.x)
}

/// Pdf of [`square_to_cosine_hemisphere`]: max(v.z, 0)/π.
pub fn cosine_hemisphere_pdf(v: Vec3) -> f32 {
    v.z.max(0.0) * FRAC_1_PI
}

/// Largest exponent the lobe functions accept; larger (or +inf) values are clamped so that
/// 1/(n+1) stays a positive normal number.
const MAX_LOBE_EXPONENT: f64 = 1e30;

#[inline]
fn lobe_exponent(n: f32) -> f64 {
    // NaN and negative exponents are not meaningful; treat them as the uniform lobe (n = 0)
    // rather than propagating NaN into a renderer's path throughput.
    if n >= 0.0 {
        (n as f64).min(MAX_LOBE_EXPONENT)
    } else {
        0.0
    }
}

/// Phong lobe around +Z: cos α = u.y^(1/(n+1)), φ = 2π u.x; pdf (n+1)/(2π) cos^n α.
///
/// Computed in f64 through logarithms, with sin²α = −expm1(2 ln(u.y)/(n+1)), so that the
/// x and y components keep full relative precision even for n = 10⁶ where cos α rounds to 1.
pub fn square_to_cos_lobe(u: Vec2, n: f32) -> Vec3 {
    let n = lobe_exponent(n);
    let l = (u.y.max(0.0) as f64).ln() / (n + 1.0); // ≤ 0, −inf at u.y = 0 (the horizon)
    let cos_a = l.exp();
    let sin_a = (-(2.0 * l).exp_m1()).max(0.0).sqrt();
    let (sp, cp) = (2.0 * std::f64::consts::PI * u.x as f64).sin_cos();
    Vec3::new((sin_a * cp) as f32, (sin_a * sp) as f32, cos_a as f32)
}

/// Pdf of [`square_to_cos_lobe`]: (n+1)/(2π)·max(0, v.z)^n for unit v (0 below the horizon;
/// at v.z = 0 it is 1/(2π) for n = 0 and 0 otherwise).
///
/// cos α is taken as v.z/|v| but its logarithm comes from sin²α = (x²+y²)/|v|² near the pole,
/// where v.z alone has too few bits (f32 resolves 1 − cos α only to 6·10⁻⁸).
pub fn cos_lobe_pdf(v: Vec3, n: f32) -> f32 {
    let n = lobe_exponent(n);
    let norm = (n + 1.0) * (INV_2PI as f64);
    if v.z < 0.0 || v.z.is_nan() {
        return 0.0;
    }
    if n == 0.0 {
        return norm as f32;
    }
    if v.z == 0.0 {
        return 0.0;
    }
    let (x, y, z) = (v.x as f64, v.y as f64, v.z as f64);
    let r2 = x * x + y * y;
    let len2 = r2 + z * z;
    let s2 = r2 / len2;
    let ln_cos = if s2 < 0.5 {
        0.5 * (-s2).ln_1p()
    } else {
        0.5 * (z * z / len2).ln()
    };
    (norm * (n * ln_cos).exp()) as f32
}

/// Uniform point on the unit disk by Shirley–Chiu's concentric map of [0,1)² (area preserving
/// up to the constant π/4 per unit, low distortion).
pub fn square_to_concentric_disk(u: Vec2) -> Vec2 {
    let o = 2.0 * u - Vec2::ONE;
    if o.x == 0.0 && o.y == 0.0 {
        return Vec2::ZERO;
    }
    let (r, theta) = if o.x.abs() > o.y.abs() {
        (o.x, FRAC_PI_4 * (o.y / o.x))
    } else {
        (o.y, 2.0 * FRAC_PI_4 - FRAC_PI_4 * (o.x / o.y))
    };
    let (s, c) = theta.sin_cos();
    Vec2::new(r * c, r * s)
}

/// Pdf of [`square_to_concentric_disk`] with respect to area: 1/π inside the unit disk.
pub fn concentric_disk_pdf() -> f32 {
    FRAC_1_PI
}

/// Pdf of [`square_to_concentric_disk`] at `p`: 1/π for |p| ≤ 1, else 0.
pub fn concentric_disk_pdf_at(p: Vec2) -> f32 {
    if p.length_squared() <= 1.0 {
        FRAC_1_PI
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_is_orthonormal_everywhere_including_poles() {
        let dirs = [
            Vec3::Z,
            -Vec3::Z,
            Vec3::new(0.0, 0.0, -0.0),
            Vec3::X,
            Vec3::Y,
            Vec3::new(1e-8, 0.0, -1.0).normalize(),
            Vec3::new(-1e-7, 1e-7, 1.0).normalize(),
            Vec3::new(0.3, -0.4, 0.866).normalize(),
            Vec3::new(0.6, 0.8, -1e-9).normalize(),
        ];
        for n in dirs {
            let n = if n.length_squared() == 0.0 {
                Vec3::Z
            } else {
                n
            };
            let f = Frame::from_z(n);
            for v in [f.s, f.t, f.n] {
                assert!(v.is_finite(), "{n:?} {f:?}");
                assert!((v.length() - 1.0).abs() < 1e-5, "{n:?} {f:?}");
            }
            assert!(f.s.dot(f.t).abs() < 1e-5 && f.s.dot(f.n).abs() < 1e-5);
            assert!(f.t.dot(f.n).abs() < 1e-5);
            assert!((f.s.cross(f.t) - f.n).length() < 1e-5, "right-handed {n:?}");
            let w = Vec3::new(0.2, -0.7, 0.3);
            assert!((f.to_world(f.to_local(w)) - w).length() < 1e-5);
            assert!((f.to_world(Vec3::Z) - n).length() < 1e-6);
        }
    }

    #[test]
    fn lobe_is_finite_for_extreme_exponents_and_corners() {
        for n in [
            0.0,
            1e-6,
            1.0,
            100.0,
            1e4,
            1e6,
            1e30,
            f32::INFINITY,
            f32::NAN,
            -1.0,
        ] {
            for u in [
                Vec2::ZERO,
                Vec2::new(0.5, 1e-30),
                Vec2::new(0.999_999_9, 0.999_999_9),
                Vec2::new(0.25, 0.5),
            ] {
                let v = square_to_cos_lobe(u, n);
                assert!(v.is_finite(), "n={n} u={u:?} v={v:?}");
                assert!((v.length() - 1.0).abs() < 1e-5, "n={n} u={u:?} v={v:?}");
                let p = cos_lobe_pdf(v, n);
                assert!(p.is_finite() && p >= 0.0, "n={n} u={u:?} p={p}");
            }
        }
        assert_eq!(cos_lobe_pdf(-Vec3::Z, 10.0), 0.0);
        assert_eq!(cos_lobe_pdf(Vec3::X, 0.0), INV_2PI);
        assert_eq!(cos_lobe_pdf(Vec3::X, 3.0), 0.0);
    }

    #[test]
    fn lobe_pdf_keeps_precision_near_the_pole() {
        // For n = 1e6 the lobe half-width is ~1e-3 rad: the pdf must vary smoothly there,
        // as exp(−n α²/2), not in 6e-8 steps of v.z.
        let n = 1e6f32;
        for alpha in [1e-4f64, 5e-4, 1e-3, 2e-3] {
            let v = Vec3::new(alpha.sin() as f32, 0.0, alpha.cos() as f32);
            let want = (n as f64 + 1.0) / (2.0 * std::f64::consts::PI) * alpha.cos().powf(n as f64);
            let got = cos_lobe_pdf(v, n) as f64;
            assert!(
                (got - want).abs() <= 1e-4 * want.max(1e-30),
                "{alpha}: {got} vs {want}"
            );
        }
    }

    #[test]
    fn lobe_n0_is_uniform_hemisphere_and_n1_is_cosine_in_distribution() {
        let u = Vec2::new(0.3, 0.7);
        let a = square_to_cos_lobe(u, 0.0);
        let b = square_to_uniform_hemisphere(u);
        assert!((a - b).length() < 1e-6);
        let v = Vec3::new(0.3, 0.4, (1.0f32 - 0.25).sqrt());
        assert!((cos_lobe_pdf(v, 1.0) - cosine_hemisphere_pdf(v)).abs() < 1e-6);
    }

    #[test]
    fn disk_stays_in_disk() {
        for i in 0..64 {
            for j in 0..64 {
                let p = square_to_concentric_disk(Vec2::new(i as f32 / 63.0, j as f32 / 63.0));
                assert!(p.is_finite() && p.length() <= 1.0 + 1e-6);
            }
        }
    }
}
