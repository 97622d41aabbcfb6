//! The physically plausible Phong BRDF (Lafortune and Willems 1994), SPEC section 4.
//!
//! Conventions (every method): directions live in the **local shading frame**, z = shading
//! normal N, and are unit vectors pointing *away* from the surface (wo towards the viewer, wi
//! towards the light). The mirror direction of wo is R = 2(N·wo)N − wo = (−wo.x, −wo.y, wo.z).
//! The BRDF is one-sided: it is zero unless both wo and wi are strictly above the surface; an
//! integrator that hits a back face flips its shading frame before calling in.
//!
//! Numerics: the lobe term max(0, cos α)^n is evaluated in f64 as exp(n·ln cos α), with cos α
//! taken from the normalised f64 dot product. At n = 10⁶ the lobe is about 10⁻³ rad wide, so
//! 1 − cos α ≈ 10⁻⁶ is only a handful of f32 ulps; in f64 it keeps ten significant digits,
//! which keeps `eval`/`pdf` smooth across the lobe and `f·cos/pdf` well conditioned.

use glam::{DVec3, Vec2, Vec3};

use crate::sampling::warp::{square_to_cos_lobe, square_to_cosine_hemisphere, Frame};
use crate::Rgb;

/// The largest Phong exponent the renderer uses (SPEC section 4: n is clamped to [0, 10⁶]).
pub const MAX_EXPONENT: f32 = 1e6;

const INV_PI: f64 = std::f64::consts::FRAC_1_PI;
const INV_TWO_PI: f64 = 0.5 * std::f64::consts::FRAC_1_PI;

/// A Phong BRDF f = ρd/π + ρs·(n+2)/(2π)·max(0, cos α)^n with its sampling probabilities
/// pd = max(ρd)/s, ps = max(ρs)/s, s = max(ρd) + max(ρs) (so pd + ps = 1, or both 0 when black).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Phong {
    rho_d: Rgb,
    rho_s: Rgb,
    n: f32,
    pd: f32,
    ps: f32,
}

/// One direction drawn by [`Phong::sample`]: `f` = f(wo, wi), `pdf` = the mixture pdf of wi
/// (solid angle), `weight` = f·cos θi / pdf (finite, ≥ 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BsdfSample {
    /// The sampled incident direction (local frame, unit, wi.z > 0).
    pub wi: Vec3,
    /// The BRDF value f(wo, wi) (both components, not only the sampled one).
    pub f: Rgb,
    /// The mixture pdf pd·cos θi/π + ps·(n+1)/(2π)·cos^n α, per steradian.
    pub pdf: f32,
    /// The throughput factor f·cos θi / pdf.
    pub weight: Rgb,
}

/// Replaces negative or non-finite components by 0: `Phong::new` must never produce NaN.
fn sanitize(c: Rgb) -> Rgb {
    let fix = |x: f32| if x.is_finite() && x > 0.0 { x } else { 0.0 };
    Rgb::new(fix(c.x), fix(c.y), fix(c.z))
}

/// max(0, c)^n computed as exp(n·ln c); 0 for c ≤ 0 (or NaN) even when n = 0, so the lobe's
/// support is exactly the hemisphere about R that its sampler covers.
pub(crate) fn cos_pow(c: f64, n: f64) -> f64 {
    if c.is_nan() || c <= 0.0 {
        0.0
    } else if n == 0.0 || c >= 1.0 {
        1.0
    } else {
        (n * c.ln()).exp()
    }
}

/// The mirror direction R = (−wo.x, −wo.y, wo.z) of wo about the shading normal z.
pub fn mirror(wo: Vec3) -> Vec3 {
    Vec3::new(-wo.x, -wo.y, wo.z)
}

/// x > 0, false for NaN: the guard every direction and pdf passes before it is used.
fn positive(x: f32) -> bool {
    x > 0.0
}

/// cos of the angle between wi and R(wo), from the normalised f64 dot product (0 if degenerate).
fn cos_alpha(wo: Vec3, wi: Vec3) -> f64 {
    let r = DVec3::new(-wo.x as f64, -wo.y as f64, wo.z as f64);
    let w = wi.as_dvec3();
    let denom = (r.length_squared() * w.length_squared()).sqrt();
    if denom > 0.0 {
        (r.dot(w) / denom).clamp(-1.0, 1.0)
    } else {
        0.0
    }
}

/// cos θ of `w` (its normalised z) in f64; 0 for a zero vector.
fn cos_theta(w: Vec3) -> f64 {
    let len = w.as_dvec3().length();
    if len > 0.0 {
        w.z as f64 / len
    } else {
        0.0
    }
}

impl Phong {
    /// Builds f = ρd/π + ρs·(n+2)/(2π)·cos^n α; negative/NaN reflectances become 0 and n is
    /// clamped to [0, [`MAX_EXPONENT`]] (validation with messages belongs to [`super::Material`]).
    pub fn new(rho_d: Rgb, rho_s: Rgb, n: f32) -> Self {
        let rho_d = sanitize(rho_d);
        let rho_s = sanitize(rho_s);
        // NaN → 0 as well: f32::clamp would propagate it.
        let n = if n.is_nan() { 0.0 } else { n.clamp(0.0, MAX_EXPONENT) };
        let (mut pd, mut ps) = (rho_d.max_element(), rho_s.max_element());
        // The seed divides ps by a sum it has just changed; keep the sum in its own variable.
        let s = pd + ps;
        if s > 0.0 {
            pd /= s;
            ps /= s;
        } else {
            pd = 0.0;
            ps = 0.0;
        }
        Phong { rho_d, rho_s, n, pd, ps }
    }

    /// Diffuse reflectance ρd.
    pub fn rho_d(&self) -> Rgb {
        self.rho_d
    }

    /// Specular reflectance ρs.
    pub fn rho_s(&self) -> Rgb {
        self.rho_s
    }

    /// Phong exponent n ∈ [0, 10⁶].
    pub fn exponent(&self) -> f32 {
        self.n
    }

    /// Probability of sampling the diffuse component: pd = max(ρd)/(max(ρd) + max(ρs)).
    pub fn diffuse_probability(&self) -> f32 {
        self.pd
    }

    /// Probability of sampling the specular lobe: ps = max(ρs)/(max(ρd) + max(ρs)) = 1 − pd.
    pub fn specular_probability(&self) -> f32 {
        self.ps
    }

    /// True when ρd = ρs = 0 (f ≡ 0; [`Phong::sample`] always returns `None`).
    pub fn is_black(&self) -> bool {
        self.pd == 0.0 && self.ps == 0.0
    }

    /// f(wo, wi) = ρd/π + ρs·(n+2)/(2π)·max(0, cos α)^n; 0 unless wo.z > 0 and wi.z > 0.
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Rgb {
        self.eval_pdf(wo, wi).0
    }

    /// The sampling density of wi (per steradian): pd·cos θi/π + ps·(n+1)/(2π)·max(0, cos α)^n
    /// for wi.z > 0 and wo.z > 0, else 0; it integrates to 1 minus the lobe mass below the surface.
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        self.eval_pdf(wo, wi).1
    }

    /// `(eval, pdf)` in one pass, sharing the lobe term.
    pub fn eval_pdf(&self, wo: Vec3, wi: Vec3) -> (Rgb, f32) {
        let (f, pdf) = self.eval_pdf_f64(wo, wi);
        (f, pdf as f32)
    }

    /// f (f32) and the pdf in f64, so that `sample` can form f·cos/pdf before rounding the pdf.
    fn eval_pdf_f64(&self, wo: Vec3, wi: Vec3) -> (Rgb, f64) {
        if !(positive(wo.z) && positive(wi.z)) {
            return (Rgb::ZERO, 0.0);
        }
        let n = self.n as f64;
        let lobe = cos_pow(cos_alpha(wo, wi), n);
        let f = self.rho_d * INV_PI as f32 + self.rho_s * ((n + 2.0) * INV_TWO_PI * lobe) as f32;
        let pdf = self.pd as f64 * cos_theta(wi) * INV_PI + self.ps as f64 * (n + 1.0) * INV_TWO_PI * lobe;
        (f, pdf)
    }

    /// Draws wi: with probability pd (`u_component` < pd, or ps = 0) a cosine-weighted direction
    /// about z, else a cos^n lobe direction about R (both from `u`); `None` is a zero-weight
    /// sample (lobe direction below the surface, wo.z ≤ 0, black BRDF, zero pdf) to be counted.
    pub fn sample(&self, wo: Vec3, u_component: f32, u: Vec2) -> Option<BsdfSample> {
        if self.is_black() || !positive(wo.z) {
            return None;
        }
        // `<` (not the seed's `<=`): with pd = 0 the diffuse branch is never taken. `ps == 0`
        // too, so that u_component = 1 (a caller's closed interval) cannot pick an empty lobe.
        let wi = if u_component < self.pd || self.ps == 0.0 {
            square_to_cosine_hemisphere(u)
        } else {
            let r = mirror(wo).normalize_or_zero();
            if r == Vec3::ZERO {
                return None;
            }
            Frame::from_z(r).to_world(square_to_cos_lobe(u, self.n))
        };
        if !positive(wi.z) {
            return None;
        }
        let (f, pdf) = self.eval_pdf_f64(wo, wi);
        let pdf32 = pdf as f32;
        if !(positive(pdf32) && pdf32.is_finite()) {
            return None;
        }
        // f·cos/pdf is bounded by max(ρd/pd, ρs·(n+2)/((n+1)·ps)) per channel; forming it in f64
        // keeps that bound even when the pdf is tiny.
        let k = cos_theta(wi) / pdf;
        let weight = Rgb::new((f.x as f64 * k) as f32, (f.y as f64 * k) as f32, (f.z as f64 * k) as f32);
        if !(weight.is_finite() && f.is_finite()) {
            return None;
        }
        Some(BsdfSample { wi, f, pdf: pdf32, weight })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn probabilities_sum_to_one() {
        let cases = [
            (Rgb::splat(0.5), Rgb::splat(0.5)),
            (Rgb::new(0.2, 0.7, 0.1), Rgb::new(0.05, 0.1, 0.3)),
            (Rgb::splat(1.0), Rgb::ZERO),
            (Rgb::ZERO, Rgb::splat(0.04)),
            (Rgb::new(0.8, 0.0, 0.0), Rgb::new(0.0, 0.0, 0.2)),
            (Rgb::splat(1e-30), Rgb::splat(3e-38)),
        ];
        for (d, s) in cases {
            let p = Phong::new(d, s, 10.0);
            let sum = p.diffuse_probability() + p.specular_probability();
            assert!((sum - 1.0).abs() <= 1e-6, "{d} {s}: pd + ps = {sum}");
        }
        // And over a deterministic spread of random reflectances, zeros included.
        let mut rng = crate::sampling::xorshift::XorShift64::new(0x2545_f491);
        let mut next = move || {
            let v = rng.next_f32();
            if v < 0.1 {
                0.0
            } else {
                v
            }
        };
        for _ in 0..10_000 {
            let d = Rgb::new(next(), next(), next());
            let s = Rgb::new(next(), next(), next()) * next();
            let p = Phong::new(d, s, 1.0);
            let sum = p.diffuse_probability() + p.specular_probability();
            if d == Rgb::ZERO && s == Rgb::ZERO {
                assert!(p.is_black());
            } else {
                assert!((sum - 1.0).abs() <= 1e-6, "{d} {s}: pd + ps = {sum}");
            }
        }
        let black = Phong::new(Rgb::ZERO, Rgb::ZERO, 10.0);
        assert!(black.is_black());
        assert_eq!(black.diffuse_probability(), 0.0);
        assert_eq!(black.specular_probability(), 0.0);
        assert!(black.sample(Vec3::Z, 0.3, Vec2::splat(0.5)).is_none());
    }

    #[test]
    fn seed_slip_would_not_sum_to_one() {
        // The lecture's `pd /= pd + ps; ps /= pd + ps;` for ρd = 0.2, ρs = 0.6 gives
        // 0.25 + 0.706 ≠ 1; the corrected form gives 0.25 + 0.75.
        let (mut pd, mut ps) = (0.2f32, 0.6f32);
        pd /= pd + ps;
        ps /= pd + ps;
        assert!((pd + ps - 1.0).abs() > 0.01);
        let p = Phong::new(Rgb::splat(0.2), Rgb::splat(0.6), 5.0);
        assert!((p.diffuse_probability() - 0.25).abs() < 1e-6);
        assert!((p.specular_probability() - 0.75).abs() < 1e-6);
    }

    #[test]
    fn component_choice_respects_empty_components() {
        // u_component = 1 (a closed-interval caller) must not pick the empty lobe of a pure
        // diffuse BRDF: at grazing wo that lobe would put the direction below the surface.
        let wo = Vec3::new(1.0, 0.0, 0.01).normalize();
        let diffuse = Phong::new(Rgb::splat(0.5), Rgb::ZERO, 10.0);
        for uy in [0.1, 0.5, 0.9] {
            let s = diffuse.sample(wo, 1.0, Vec2::new(0.5, uy)).expect("a diffuse sample");
            assert!((s.weight - Rgb::splat(0.5)).abs().max_element() < 1e-5);
        }
        // u_component = 0 never picks the empty diffuse side of a pure specular BRDF.
        let spec = Phong::new(Rgb::ZERO, Rgb::splat(0.5), 1e4);
        let s = spec.sample(Vec3::Z, 0.0, Vec2::splat(0.5)).expect("a lobe sample");
        assert!(s.wi.z > 0.99);
    }

    #[test]
    fn eval_formula_and_support() {
        let p = Phong::new(Rgb::splat(0.3), Rgb::splat(0.5), 20.0);
        let wo = Vec3::new(0.6, 0.0, 0.8);
        let r = mirror(wo);
        let f = p.eval(wo, r);
        let expect = 0.3 / std::f32::consts::PI + 0.5 * 22.0 / (2.0 * std::f32::consts::PI);
        assert!((f.x - expect).abs() < 1e-5 * expect);
        assert_eq!(p.eval(wo, Vec3::new(0.0, 0.6, -0.8)), Rgb::ZERO);
        assert_eq!(p.eval(Vec3::new(0.6, 0.0, -0.8), Vec3::Z), Rgb::ZERO);
        assert_eq!(p.pdf(wo, Vec3::new(0.0, 0.0, -1.0)), 0.0);
        // cos α < 0 contributes no lobe, even for n = 0.
        let p0 = Phong::new(Rgb::ZERO, Rgb::ONE, 0.0);
        let wo = Vec3::new(0.8, 0.0, 0.6);
        let wi = Vec3::new(0.8, 0.0, 0.6); // cos α = −0.64 + 0.36 < 0
        assert_eq!(p0.eval(wo, wi), Rgb::ZERO);
        assert_eq!(p0.pdf(wo, wi), 0.0);
    }

    #[test]
    fn extreme_inputs_stay_finite() {
        let wos = [
            Vec3::Z,
            Vec3::new(1.0, 0.0, 1e-7).normalize(),
            Vec3::new(1.0, 0.0, 1e-3).normalize(),
            Vec3::new(0.0, 1.0, f32::MIN_POSITIVE).normalize(),
        ];
        for n in [0.0, 1.0, 1e6, f32::INFINITY, f32::NAN, -3.0] {
            for (d, s) in [
                (Rgb::ZERO, Rgb::ONE),
                (Rgb::ONE, Rgb::ZERO),
                (Rgb::splat(0.5), Rgb::splat(0.5)),
                (Rgb::new(f32::NAN, -1.0, 0.5), Rgb::new(0.1, f32::INFINITY, 0.0)),
            ] {
                let p = Phong::new(d, s, n);
                assert!(p.exponent().is_finite());
                for wo in wos {
                    for i in 0..64 {
                        let u = Vec2::new((i % 8) as f32 / 8.0, (i / 8) as f32 / 8.0);
                        for uc in [0.0, 0.49, 0.999_999] {
                            if let Some(sm) = p.sample(wo, uc, u) {
                                assert!(sm.wi.z > 0.0);
                                assert!(sm.pdf > 0.0 && sm.pdf.is_finite());
                                assert!(sm.f.is_finite() && sm.weight.is_finite());
                            }
                        }
                        let wi = Vec3::new(u.x - 0.5, u.y - 0.5, 0.3).normalize();
                        assert!(p.eval(wo, wi).is_finite());
                        assert!(p.pdf(wo, wi).is_finite());
                    }
                }
            }
        }
    }
}
