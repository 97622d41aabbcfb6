//! Phong BRDF properties by deterministic quadrature: the pdf integrates to 1 minus the lobe
//! mass lost below the surface, eval is reciprocal, the directional albedo is ≤ 1 (= ρd for pure
//! diffuse), and every sample's weight f·cos/pdf is finite and consistent with eval/pdf.

use embrace::bsdf::{Phong, MAX_EXPONENT};
use embrace::Rgb;
use glam::{DVec3, Vec2, Vec3};
use std::f64::consts::PI;

const EXPONENTS: [f32; 7] = [0.0, 1.0, 10.0, 100.0, 1000.0, 1e4, MAX_EXPONENT];
const ANGLES_DEG: [f64; 4] = [0.0, 45.0, 80.0, 89.0];

/// (ρd, ρs) mixes: pure diffuse, pure specular, 50/50, coloured.
fn mixes() -> [(Rgb, Rgb); 4] {
    [
        (Rgb::splat(0.8), Rgb::ZERO),
        (Rgb::ZERO, Rgb::splat(0.9)),
        (Rgb::splat(0.5), Rgb::splat(0.5)),
        (Rgb::new(0.6, 0.3, 0.1), Rgb::new(0.1, 0.4, 0.2)),
    ]
}

/// wo at `deg` from the normal, turned by an arbitrary azimuth so nothing is axis-aligned.
fn wo_at(deg: f64) -> Vec3 {
    let (t, p) = (deg.to_radians(), 0.7f64);
    Vec3::new((t.sin() * p.cos()) as f32, (t.sin() * p.sin()) as f32, t.cos() as f32).normalize()
}

/// An orthonormal frame (e1, e2, R) about the mirror direction R of wo, with e1 in the plane of
/// R and the normal, so the integrands are symmetric under φ → −φ.
fn lobe_frame(wo: Vec3) -> (DVec3, DVec3, DVec3) {
    let r = DVec3::new(-wo.x as f64, -wo.y as f64, wo.z as f64).normalize();
    let z_perp = DVec3::Z - r * r.z;
    let e1 = if z_perp.length() > 1e-9 { z_perp.normalize() } else { DVec3::X };
    (e1, r.cross(e1), r)
}

/// ∫ over the sphere of `g(w) dω`, in the lobe frame of wo with α = π t⁴ (dense near R, so a
/// 10⁻³ rad lobe still spans ~70 rows) and the φ → −φ symmetry; midpoint rule, nt × nphi.
fn integrate_sphere(wo: Vec3, nt: usize, nphi: usize, g: impl Fn(Vec3) -> f64) -> f64 {
    let (e1, e2, e3) = lobe_frame(wo);
    let mut total = 0.0;
    for i in 0..nt {
        let t = (i as f64 + 0.5) / nt as f64;
        let alpha = PI * t.powi(4);
        let d_alpha = 4.0 * PI * t.powi(3) / nt as f64;
        let (sa, ca) = alpha.sin_cos();
        let mut ring = 0.0;
        for j in 0..nphi {
            let phi = PI * (j as f64 + 0.5) / nphi as f64;
            let (sp, cp) = phi.sin_cos();
            let w = (e1 * (sa * cp) + e2 * (sa * sp) + e3 * ca).as_vec3();
            ring += g(w);
        }
        // Half circle sampled, doubled by symmetry.
        total += ring * (2.0 * PI / nphi as f64) * sa * d_alpha;
    }
    total
}

/// The share of the cos^n lobe about R (R at θr from the normal) that lies below the surface:
/// ∫₀¹ g(α(x)) dx with cos α = x^(1/(n+1)) (x is the lobe's CDF variable), g = the fraction of
/// the ring at cone angle α that is below the horizon = 1 − acos(k)/π, k = −cot α cot θr.
fn lost_lobe_mass(theta_r: f64, n: f64) -> f64 {
    let steps = 200_000;
    let (st, ct) = theta_r.sin_cos();
    let mut sum = 0.0;
    for i in 0..steps {
        let x = (i as f64 + 0.5) / steps as f64;
        let ca = (x.ln() / (n + 1.0)).exp();
        let sa = (1.0 - ca * ca).max(0.0).sqrt();
        // Below the horizon: ca·ct + sa·st·cos φ < 0 ⇔ cos φ < k.
        let frac = if sa * st <= 0.0 {
            if ca * ct < 0.0 {
                1.0
            } else {
                0.0
            }
        } else {
            let k = -ca * ct / (sa * st);
            if k <= -1.0 {
                0.0
            } else if k >= 1.0 {
                1.0
            } else {
                1.0 - k.acos() / PI
            }
        };
        sum += frac;
    }
    sum / steps as f64
}

#[test]
fn quadrature_is_exact_on_cosine() {
    // Sanity of the quadrature itself: ∫ cos⁺θ/π dω = 1 in every lobe frame used below.
    for deg in ANGLES_DEG {
        let wo = wo_at(deg);
        let v = integrate_sphere(wo, 1024, 256, |w| (w.z.max(0.0) as f64) / PI);
        assert!((v - 1.0).abs() < 2e-4, "wo {deg}°: {v}");
    }
}

#[test]
fn pdf_integrates_to_one_minus_lost_lobe_mass() {
    for n in EXPONENTS {
        for (d, s) in mixes() {
            let p = Phong::new(d, s, n);
            for deg in ANGLES_DEG {
                let wo = wo_at(deg);
                let integral = integrate_sphere(wo, 1024, 256, |w| p.pdf(wo, w) as f64);
                let lost = lost_lobe_mass(deg.to_radians(), n as f64);
                let expect = 1.0 - p.specular_probability() as f64 * lost;
                // Measured quadrature error: ≤ 1.2e-4 for n ≥ 1, 5.7e-4 for n = 0 (whose lobe
                // jumps to 0 at α = 90°, inside a quadrature row). A pdf normalised with n + 2
                // instead of n + 1 would miss by 1/(n+1) = 1e-3 at n = 1000.
                let tol = if n == 0.0 { 1e-3 } else { 3e-4 };
                assert!(
                    (integral - expect).abs() < tol,
                    "n {n}, ρd {d}, ρs {s}, wo {deg}°: ∫pdf = {integral}, expected {expect} \
                     (lost lobe mass {lost})"
                );
                assert!(integral <= 1.0 + tol);
                if lost < 1e-9 {
                    assert!((integral - 1.0).abs() < tol);
                }
            }
        }
    }
}

#[test]
fn lost_lobe_mass_reference() {
    // Closed forms for n = 0 (uniform hemisphere about R): wo at 0° loses nothing, at 90° half.
    assert!(lost_lobe_mass(0.0, 0.0).abs() < 1e-9);
    assert!((lost_lobe_mass(PI / 2.0 - 1e-9, 0.0) - 0.5).abs() < 1e-4);
    // Large n, moderate angle: nothing lost.
    assert!(lost_lobe_mass(45f64.to_radians(), 1e4) < 1e-12);
}

#[test]
fn eval_is_reciprocal() {
    // A deterministic stream of uniforms, good enough for picking directions.
    let mut rng = embrace::sampling::xorshift::XorShift64::new(0x9e37_79b9);
    let mut next = move || rng.next_f32();
    for n in EXPONENTS {
        for (d, s) in mixes() {
            let p = Phong::new(d, s, n);
            for _ in 0..200 {
                let a = Vec3::new(next() - 0.5, next() - 0.5, next()).normalize();
                let wo = Phong::new(Rgb::ZERO, Rgb::ONE, n.min(50.0))
                    .sample(a, 0.5, Vec2::new(next(), next()))
                    .map(|s| s.wi)
                    .unwrap_or(a);
                let wi = if next() < 0.5 {
                    // Near the mirror direction, where the lobe is large.
                    Vec3::new(-a.x, -a.y, a.z)
                } else {
                    Vec3::new(next() - 0.5, next() - 0.5, next()).normalize()
                };
                let (f1, f2) = (p.eval(wo, wi), p.eval(wi, wo));
                let scale = f1.max_element().max(f2.max_element()).max(1e-30);
                assert!((f1 - f2).abs().max_element() <= 1e-4 * scale, "n {n}: f(wo,wi) {f1} vs f(wi,wo) {f2}");
            }
        }
    }
}

#[test]
fn directional_albedo_is_at_most_one() {
    for n in EXPONENTS {
        for deg in ANGLES_DEG {
            let wo = wo_at(deg);
            // Pure diffuse: exactly ρd.
            let diffuse = Phong::new(Rgb::new(0.7, 0.2, 1.0), Rgb::ZERO, n);
            let a = integrate_sphere(wo, 1024, 256, |w| (diffuse.eval(wo, w).x * w.z.max(0.0)) as f64);
            assert!((a - 0.7).abs() < 2e-4, "diffuse albedo {a}");
            for rho_s in [1.0, 0.5] {
                let p = Phong::new(Rgb::splat(1.0 - rho_s), Rgb::splat(rho_s), n);
                let a = integrate_sphere(wo, 1024, 256, |w| (p.eval(wo, w).x * w.z.max(0.0)) as f64);
                assert!(a <= 1.0 + 2e-3, "n {n}, ρs {rho_s}, wo {deg}°: albedo {a} > 1");
                assert!(a > 0.0);
            }
        }
    }
}

#[test]
fn sample_weights_are_finite_and_consistent() {
    let grazing =
        [wo_at(0.0), wo_at(45.0), wo_at(80.0), wo_at(89.0), wo_at(89.99), Vec3::new(1.0, 0.0, 1e-6).normalize()];
    let m = 32;
    for n in EXPONENTS {
        for (d, s) in mixes() {
            let p = Phong::new(d, s, n);
            // f·cos/pdf ≤ max(ρd/pd, ρs·(n+2)/((n+1)·ps)) per channel (the mixture bound).
            let bound_d = if p.diffuse_probability() > 0.0 { d / p.diffuse_probability() } else { Rgb::ZERO };
            let bound_s = if p.specular_probability() > 0.0 {
                s * ((n as f64 + 2.0) / (n as f64 + 1.0)) as f32 / p.specular_probability()
            } else {
                Rgb::ZERO
            };
            let bound = bound_d.max(bound_s) * 1.0001 + Rgb::splat(1e-6);
            for wo in grazing {
                for i in 0..m * m {
                    let u = Vec2::new(((i % m) as f32 + 0.5) / m as f32, ((i / m) as f32 + 0.5) / m as f32);
                    for uc in [0.1, 0.9] {
                        let Some(smp) = p.sample(wo, uc, u) else {
                            continue;
                        };
                        assert!(smp.wi.z > 0.0 && smp.wi.is_finite());
                        assert!((smp.wi.length() - 1.0).abs() < 1e-5);
                        assert!(smp.pdf > 0.0 && smp.pdf.is_finite());
                        assert!(smp.weight.is_finite() && smp.weight.min_element() >= 0.0);
                        assert!(
                            smp.weight.cmple(bound).all(),
                            "n {n}, wo {wo}: weight {} above bound {bound}",
                            smp.weight
                        );
                        let (f, pdf) = p.eval_pdf(wo, smp.wi);
                        assert!((smp.pdf - pdf).abs() <= 1e-5 * pdf);
                        assert!((smp.f - f).abs().max_element() <= 1e-5 * f.max_element());
                        let w = f * smp.wi.z / pdf;
                        assert!((smp.weight - w).abs().max_element() <= 1e-4 * w.max_element());
                    }
                }
            }
        }
    }
}

/// Variance of the per-sample weight f·cos/pdf (luminance) at wo = 45°, n = 100, with None
/// counted as weight 0; run with `cargo test --test bsdf_phong -- --ignored --nocapture`.
#[test]
#[ignore]
fn measure_weight_variance() {
    let wo = wo_at(45.0);
    let m = 1024;
    for (label, d, s) in [
        ("diffuse-only ρd=0.8", Rgb::splat(0.8), Rgb::ZERO),
        ("specular-only ρs=0.8", Rgb::ZERO, Rgb::splat(0.8)),
        ("mixed ρd=0.4 ρs=0.4", Rgb::splat(0.4), Rgb::splat(0.4)),
        ("coloured ρd=(0.6,0.3,0.1) ρs=(0.1,0.4,0.2)", Rgb::new(0.6, 0.3, 0.1), Rgb::new(0.1, 0.4, 0.2)),
    ] {
        for n in [10.0, 100.0, 1e4] {
            let p = Phong::new(d, s, n);
            let (mut sum, mut sum2, mut count) = (0.0f64, 0.0f64, 0u64);
            let mut state = 12345u64;
            for i in 0..m * m {
                // Stratified u, hashed component choice.
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                let uc = (state >> 40) as f32 / (1u64 << 24) as f32;
                let u = Vec2::new(((i % m) as f32 + 0.5) / m as f32, ((i / m) as f32 + 0.5) / m as f32);
                let w = p.sample(wo, uc, u).map_or(0.0, |s| embrace::luminance(s.weight) as f64);
                sum += w;
                sum2 += w * w;
                count += 1;
            }
            let mean = sum / count as f64;
            let var = (sum2 / count as f64 - mean * mean).max(0.0);
            println!("{label:45} n {n:>7}: mean {mean:.5} (albedo), variance {var:.3e}");
        }
    }
}
