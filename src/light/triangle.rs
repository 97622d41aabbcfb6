//! Sampling a triangle as seen from a point: uniformly in the solid angle it subtends (Arvo 1995,
//! "Stratified sampling of spherical triangles", in pbrt-v4's robust form), or uniformly in its
//! area where it is far from the point (where the two differ little and Ω would cost more than
//! it saves), or where its solid angle is too small (or too large) for f32 spherical trigonometry.
//!
//! Which of the two is used depends only on (point, triangle) — first [`far`], from the centroid
//! and the corners alone, then the solid angle Ω that [`solid_angle`] computes — never on the
//! sample, and [`sample`] and [`pdf`] decide by the same functions on the same inputs, so [`pdf`]
//! of a direction that hits the triangle is exactly (bit for bit) the density [`sample`] drew it
//! with: 1/Ω, or d²/(A·|cos θ_l|) by area. MIS weights rely on it: a BRDF ray that hits the
//! emitter is weighed with the density the light sample would have had.

use glam::{Quat, Vec2, Vec3};
use std::f32::consts::PI;

/// Below this solid angle (sr) the triangle is sampled by area: Arvo's angles lose their digits.
pub const MIN_SPHERICAL: f32 = 3e-4;
/// Above this solid angle (sr, near a hemisphere) the triangle is sampled by area too: Arvo's
/// construction degenerates as the spherical triangle approaches a great circle.
pub const MAX_SPHERICAL: f32 = 6.22;

/// A direction towards a triangle, with the point it reaches.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TriangleSample {
    /// Unit direction from the reference point to `point`.
    pub dir: Vec3,
    /// Distance along `dir` to `point`.
    pub dist: f32,
    /// The point on the triangle.
    pub point: Vec3,
    /// Its barycentrics (u, v) of corners 1 and 2, as a [`crate::accel::Hit`] gives them.
    pub uv: Vec2,
    /// Density of `dir` per unit solid angle.
    pub pdf: f32,
}

/// The solid angle triangle `v` subtends at `p` (Van Oosterom and Strackee 1983):
/// Ω = |2·atan2(a·(b×c), 1 + a·b + b·c + c·a)| with a, b, c the unit directions to the corners.
#[inline]
pub fn solid_angle(v: &[Vec3; 3], p: Vec3) -> f32 {
    solid_angle_of(&corners(v, p))
}

/// The unit directions from `p` to the corners of `v` (zero for a corner at `p`).
#[inline]
fn corners(v: &[Vec3; 3], p: Vec3) -> [Vec3; 3] {
    [(v[0] - p).normalize_or_zero(), (v[1] - p).normalize_or_zero(), (v[2] - p).normalize_or_zero()]
}

/// [`solid_angle`] from the unit corner directions.
#[inline]
fn solid_angle_of(&[a, b, c]: &[Vec3; 3]) -> f32 {
    let num = a.dot(b.cross(c));
    let den = 1.0 + a.dot(b) + b.dot(c) + c.dot(a);
    (2.0 * num.atan2(den)).abs()
}

/// Whether the triangle is sampled by solid angle from `p` (else by area), from Ω alone.
#[inline]
fn spherical(omega: f32) -> bool {
    (MIN_SPHERICAL..=MAX_SPHERICAL).contains(&omega)
}

/// A triangle is "far" from p where |p − c|² > FAR_K·r² (c its centroid, r its bounding radius
/// about c), i.e. it lies within a cone of half-angle asin(1/4) = 14.5° about the direction to c;
/// there it is sampled by area without computing Ω. Over such a triangle d and cos θ_l vary by
/// less than a factor (1 + 1/4)/(1 − 1/4) each, so the area density is within a factor
/// (5/3)³ ≈ 4.6 of the uniform one at worst and much closer in practice. Measured on the Cornell
/// box (the shared `cornell_box.glb` with its materials' specular set to 0; its ceiling light two
/// triangles), 160×160, 64 spp, depth 64, seeds 1–3, relative RMSE against a converged reference
/// over the pixels off the light's edge: 3.70, 3.87, 3.81 % with Ω everywhere, 3.71, 3.87, 3.82 %
/// at K = 16 (3.74, 3.89, 3.84 % at 9; 3.80, 3.95, 3.92 % at 4; unchanged at 25 and 64), and the
/// render takes 0.86× the CPU time (median of 9 alternating runs, 2 threads; K = 9 takes 0.93×
/// and K = 25 1.04× the time of K = 16): `embrace render box.glb --width 160 --height 160
/// --spp 64 --max-depth 64 --seed 1 --uniform-env --env-scale 0 --threads 2 -o box.exr`.
pub const FAR_K: f32 = 16.0;

/// Whether `p` is far from triangle `v`: |p − c|² > [`FAR_K`]·max |vᵢ − c|², c = (v₀ + v₁ + v₂)/3
/// (NaN compares false: not far).
#[inline]
pub fn far(v: &[Vec3; 3], p: Vec3) -> bool {
    let c = (v[0] + v[1] + v[2]) * (1.0 / 3.0);
    let r2 = (v[0] - c).length_squared().max((v[1] - c).length_squared()).max((v[2] - c).length_squared());
    (p - c).length_squared() > FAR_K * r2
}

/// Angle between unit vectors, accurate near 0 and π (pbrt's AngleBetween).
#[inline]
pub(super) fn angle_between(a: Vec3, b: Vec3) -> f32 {
    if a.dot(b) < 0.0 {
        PI - 2.0 * ((a + b).length() / 2.0).min(1.0).asin()
    } else {
        2.0 * ((b - a).length() / 2.0).min(1.0).asin()
    }
}

/// v minus its component along unit w.
#[inline]
fn gram_schmidt(v: Vec3, w: Vec3) -> Vec3 {
    v - w * v.dot(w)
}

/// The point where the ray p + t·dir meets the plane of `v`, with t and barycentrics (u, v)
/// (clamped into the triangle: rounding must not place it outside); None if parallel.
#[inline]
fn on_triangle(v: &[Vec3; 3], p: Vec3, dir: Vec3) -> Option<(f32, Vec2)> {
    let (e1, e2) = (v[1] - v[0], v[2] - v[0]);
    let s1 = dir.cross(e2);
    let div = s1.dot(e1);
    if div == 0.0 || !div.is_finite() {
        return None;
    }
    let inv = 1.0 / div;
    let s = p - v[0];
    let mut b1 = (s.dot(s1) * inv).clamp(0.0, 1.0);
    let mut b2 = (dir.dot(s.cross(e1)) * inv).clamp(0.0, 1.0);
    if b1 + b2 > 1.0 {
        let sum = b1 + b2;
        b1 /= sum;
        b2 /= sum;
    }
    let t = e2.dot(s.cross(e1)) * inv;
    Some((t, Vec2::new(b1, b2)))
}

/// Samples a direction from `p` towards triangle `v` with uniforms `u` ∈ [0,1)²: by area where
/// [`far`], else by solid angle where Ω ∈ [[`MIN_SPHERICAL`], [`MAX_SPHERICAL`]], else by area
/// again; None where the sample has weight zero (a degenerate triangle, `p` in its plane).
pub fn sample(v: &[Vec3; 3], p: Vec3, u: Vec2) -> Option<TriangleSample> {
    if far(v, p) {
        return sample_area(v, p, u);
    }
    let abc = corners(v, p);
    let omega = solid_angle_of(&abc);
    if !(omega > 0.0 && omega.is_finite()) {
        return None;
    }
    if !spherical(omega) {
        return sample_area(v, p, u);
    }
    let dir = spherical_direction(&abc, omega, u)?;
    let (dist, uv) = on_triangle(v, p, dir)?;
    if !(dist > 0.0 && dist.is_finite()) {
        return None;
    }
    let point = v[0] * (1.0 - uv.x - uv.y) + v[1] * uv.x + v[2] * uv.y;
    Some(TriangleSample { dir, dist, point, uv, pdf: 1.0 / omega })
}

/// Arvo's construction over the spherical triangle of unit corners a, b, c and area Ω: the
/// sub-triangle of area u₀·Ω, then a point along its far edge. The sub-area is a share of the
/// same Ω whose inverse is the pdf (rather than of α + β + γ − π from three more angles), and
/// the angle α at a enters only as cos α and sin α, taken from the dot and cross products of
/// the edge planes' normals (accurate near 0 and π, as pbrt's AngleBetween is, without its
/// asin and the cos and sin of the result).
fn spherical_direction(&[a, b, c]: &[Vec3; 3], omega: f32, u: Vec2) -> Option<Vec3> {
    let (n_ab, n_ca) = (a.cross(b), c.cross(a));
    if n_ab.length_squared() == 0.0 || n_ca.length_squared() == 0.0 {
        return None;
    }
    let (n_ab, n_ca) = (n_ab.normalize(), -n_ca.normalize());
    let cos_alpha = n_ab.dot(n_ca).clamp(-1.0, 1.0);
    let sin_alpha = n_ab.cross(n_ca).length().min(1.0);
    let ap_pi = PI + u.x * omega;
    let (sin_ap, cos_ap) = ap_pi.sin_cos();
    let sin_phi = sin_ap * cos_alpha - cos_ap * sin_alpha;
    let cos_phi = cos_ap * cos_alpha + sin_ap * sin_alpha;
    let k1 = cos_phi + cos_alpha;
    let k2 = sin_phi - sin_alpha * a.dot(b);
    let cos_bp = ((k2 + (k2 * cos_phi - k1 * sin_phi) * cos_alpha) / ((k2 * sin_phi + k1 * cos_phi) * sin_alpha))
        .clamp(-1.0, 1.0);
    if cos_bp.is_nan() {
        return None;
    }
    let sin_bp = (1.0 - cos_bp * cos_bp).max(0.0).sqrt();
    let cp = a * cos_bp + gram_schmidt(c, a).normalize_or_zero() * sin_bp;
    let cos_theta = 1.0 - u.y * (1.0 - cp.dot(b));
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    let w = (b * cos_theta + gram_schmidt(cp, b).normalize_or_zero() * sin_theta).normalize_or_zero();
    (w != Vec3::ZERO && w.is_finite()).then_some(w)
}

/// Uniform in area (the square root warp), converted to solid angle: pdf = d² / (A·|cos θ_l|).
fn sample_area(v: &[Vec3; 3], p: Vec3, u: Vec2) -> Option<TriangleSample> {
    let su = u.x.sqrt();
    let uv = Vec2::new(su * (1.0 - u.y), su * u.y);
    let point = v[0] * (1.0 - uv.x - uv.y) + v[1] * uv.x + v[2] * uv.y;
    let d = point - p;
    let dist = d.length();
    if !(dist > 0.0 && dist.is_finite()) {
        return None;
    }
    let dir = d / dist;
    let pdf = area_pdf(v, dir, dist * dist)?;
    Some(TriangleSample { dir, dist, point, uv, pdf })
}

/// d²/(A·|n̂·dir|) of the area sampler, None where it is not a finite positive density.
#[inline]
fn area_pdf(v: &[Vec3; 3], dir: Vec3, d2: f32) -> Option<f32> {
    let n = (v[1] - v[0]).cross(v[2] - v[0]);
    let twice_area = n.length();
    let cos = (n.dot(dir) / twice_area).abs();
    let pdf = d2 / (0.5 * twice_area * cos);
    (pdf > 0.0 && pdf.is_finite()).then_some(pdf)
}

/// The density [`sample`] draws `dir` with from `p`, given that the ray p + t·dir meets the
/// triangle at distance `dist`: 1/Ω or the area density, by the same choice as [`sample`]
/// (the same [`far`], then the same Ω).
#[inline]
pub fn pdf(v: &[Vec3; 3], p: Vec3, dir: Vec3, dist: f32) -> f32 {
    if far(v, p) {
        return area_pdf(v, dir, dist * dist).unwrap_or(0.0);
    }
    let omega = solid_angle(v, p);
    if !(omega > 0.0 && omega.is_finite()) {
        return 0.0;
    }
    if spherical(omega) {
        1.0 / omega
    } else {
        area_pdf(v, dir, dist * dist).unwrap_or(0.0)
    }
}

/// Rotates `v` by `angle` about unit axis `axis` (a helper of the light tree's cones).
#[inline]
pub(crate) fn rotate(v: Vec3, axis: Vec3, angle: f32) -> Vec3 {
    Quat::from_axis_angle(axis, angle) * v
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::chi2::{self, ChiSquareConfig, SphereCap};

    /// Whether the ray p + t·dir hits triangle `v`, and where (Möller–Trumbore).
    fn hit(v: &[Vec3; 3], p: Vec3, dir: Vec3) -> Option<f32> {
        let (e1, e2) = (v[1] - v[0], v[2] - v[0]);
        let h = dir.cross(e2);
        let a = e1.dot(h);
        if a.abs() < 1e-12 {
            return None;
        }
        let f = 1.0 / a;
        let s = p - v[0];
        let uu = f * s.dot(h);
        let q = s.cross(e1);
        let vv = f * dir.dot(q);
        if !(0.0..=1.0).contains(&uu) || vv < 0.0 || uu + vv > 1.0 {
            return None;
        }
        let t = f * e2.dot(q);
        (t > 0.0).then_some(t)
    }

    /// The density per solid angle the sampler claims for any direction: 0 off the triangle.
    fn claimed(v: &[Vec3; 3], p: Vec3, dir: Vec3) -> f32 {
        hit(v, p, dir).map_or(0.0, |t| pdf(v, p, dir, t))
    }

    const NUM_TESTS: usize = 3;

    /// A cap about the direction to the centroid holding the whole triangle.
    fn cap(v: &[Vec3; 3], p: Vec3) -> SphereCap {
        let pole = ((v[0] + v[1] + v[2]) / 3.0 - p).normalize();
        let min_cos = v.iter().map(|c| (*c - p).normalize().dot(pole)).fold(1.0f32, f32::min);
        SphereCap { pole, max_one_minus_cos: ((1.0 - min_cos as f64) * 1.05).min(2.0) }
    }

    #[test]
    fn spherical_sampling_fits_its_pdf_and_area_sampling_too() {
        let big = [Vec3::new(-1.0, 1.0, -0.5), Vec3::new(1.2, 0.8, -0.7), Vec3::new(0.1, 1.1, 1.0)];
        let far = [Vec3::new(-0.01, 5.0, 0.0), Vec3::new(0.01, 5.0, 0.0), Vec3::new(0.0, 5.01, 0.01)];
        let wide = [Vec3::new(-4.0, 0.3, -4.0), Vec3::new(4.0, 0.3, -4.0), Vec3::new(0.0, 0.3, 5.0)];
        // Far by `far` (|p − c|/r ≈ 4.4) with Ω ≈ 0.1 sr, which was sampled by solid angle
        // before that test: by area now.
        let distant = [Vec3::new(-0.2, 1.0, -0.1), Vec3::new(0.2, 1.05, -0.1), Vec3::new(0.0, 0.95, 0.2)];
        // Near by `far` (|p − c|/r ≈ 2.9) and sampled by solid angle.
        let near = [Vec3::new(-0.3, 1.0, -0.1), Vec3::new(0.3, 1.1, -0.1), Vec3::new(0.0, 0.9, 0.3)];
        let branches = [(false, true), (true, false), (false, true), (true, false), (false, true)];
        for (k, v) in [big, far, wide, distant, near].iter().enumerate() {
            let p = Vec3::ZERO;
            let omega = solid_angle(v, p);
            eprintln!("triangle {k}: Ω = {omega}");
            // (far, by solid angle): each case takes the branch it is there for.
            assert_eq!((super::far(v, p), !super::far(v, p) && spherical(omega)), branches[k], "triangle {k}");
            let domain = cap(v, p);
            // Fine quadrature: the density jumps at the triangle's edges, inside bins.
            let cfg = ChiSquareConfig {
                seed: 40 + k as u64,
                num_tests: NUM_TESTS,
                samples: 100_000,
                resolution: (16, 16),
                quadrature: 8,
                ..Default::default()
            };
            let r =
                chi2::test(&domain, |u| sample(v, p, Vec2::new(u.y, u.z)).map(|s| s.dir), |d| claimed(v, p, d), &cfg);
            assert!(r.passed, "triangle {k}: {r}");
            // The pdf integrates to 1 over the cap (which holds the triangle).
            let mass = chi2::integrate(&domain, |d| claimed(v, p, d), (96, 96));
            assert!((mass - 1.0).abs() < 0.02, "triangle {k}: ∫pdf = {mass}");
        }
    }

    #[test]
    fn the_chi_square_test_rejects_a_wrong_pdf() {
        // The area density claimed for a triangle that is sampled by solid angle (a large one,
        // near the point, where the two differ most).
        let v = [Vec3::new(-1.0, 1.0, -0.5), Vec3::new(1.2, 0.8, -0.7), Vec3::new(0.1, 1.1, 1.0)];
        let p = Vec3::ZERO;
        let cfg =
            ChiSquareConfig { seed: 9, samples: 100_000, resolution: (16, 16), quadrature: 8, ..Default::default() };
        let wrong = |d: Vec3| hit(&v, p, d).and_then(|t| area_pdf(&v, d, t * t)).unwrap_or(0.0);
        let r = chi2::test(&cap(&v, p), |u| sample(&v, p, Vec2::new(u.y, u.z)).map(|s| s.dir), wrong, &cfg);
        assert!(!r.passed, "the area pdf passed for solid-angle samples: {r}");
    }

    #[test]
    fn the_pdf_of_a_sample_is_the_pdf_it_was_drawn_with() {
        let tris = [
            [Vec3::new(-1.0, 1.0, -0.5), Vec3::new(1.2, 0.8, -0.7), Vec3::new(0.1, 1.1, 1.0)],
            [Vec3::new(-0.01, 5.0, 0.0), Vec3::new(0.01, 5.0, 0.0), Vec3::new(0.0, 5.01, 0.01)],
            [Vec3::new(-0.2, 1.0, -0.1), Vec3::new(0.2, 1.05, -0.1), Vec3::new(0.0, 0.95, 0.2)],
        ];
        let mut rng = crate::sampling::xorshift::XorShift64::new(3);
        for v in &tris {
            for _ in 0..2000 {
                let u = Vec2::new(rng.next_f32(), rng.next_f32());
                let Some(s) = sample(v, Vec3::ZERO, u) else { continue };
                assert_eq!(pdf(v, Vec3::ZERO, s.dir, s.dist), s.pdf);
                assert!(((s.point - s.dir * s.dist).length()) < 1e-4 * s.dist.max(1.0));
            }
        }
    }

    #[test]
    fn sample_and_pdf_take_the_same_branch_on_either_side_of_the_far_threshold() {
        let v = [Vec3::new(-0.3, 1.0, -0.1), Vec3::new(0.3, 1.1, -0.1), Vec3::new(0.0, 0.9, 0.3)];
        let c = (v[0] + v[1] + v[2]) / 3.0;
        let w = Vec3::new(0.1, -1.0, 0.2).normalize();
        let at = |t: f32| c + w * t;
        // Bisect t to the two neighbouring points where `far` flips (a few ulps apart).
        let (mut lo, mut hi) = (0.5f32, 10.0f32);
        assert!(!far(&v, at(lo)) && far(&v, at(hi)));
        loop {
            let mid = 0.5 * (lo + hi);
            if mid == lo || mid == hi {
                break;
            }
            if far(&v, at(mid)) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        let (inside, outside) = (at(lo), at(hi));
        assert!(!far(&v, inside) && far(&v, outside) && (outside - inside).length() < 1e-5);
        let mut rng = crate::sampling::xorshift::XorShift64::new(5);
        for (p, by_area) in [(inside, false), (outside, true)] {
            let omega = solid_angle(&v, p);
            assert!(spherical(omega), "Ω = {omega}: the near side must be sampled by solid angle");
            for _ in 0..500 {
                let u = Vec2::new(rng.next_f32(), rng.next_f32());
                let Some(s) = sample(&v, p, u) else { continue };
                let want = if by_area { area_pdf(&v, s.dir, s.dist * s.dist).unwrap() } else { 1.0 / omega };
                assert_eq!(s.pdf, want, "by area: {by_area}");
                assert_eq!(pdf(&v, p, s.dir, s.dist), s.pdf, "by area: {by_area}");
            }
        }
    }
}
