//! The angular mapping of Debevec's light probes (SPEC section 3): with s = √(d.x² + d.y²) and
//! r = acos(d.z)/(2π s), u = ½ + d.x·r and v = ½ + d.y·r (v up; the image's v runs down, so
//! here v is 1 − that). The centre is the probe frame's +Z, the rim of the inscribed disk −Z;
//! texels outside the disk are never read or sampled. |dω/d(u,v)| = 4π sin(πρ)/ρ with
//! ρ = 2·|(u,v) − (½,½)|.
//!
//! Within a texel, points are uniform in the image — within the texel's part of the disk for
//! the texels the rim cuts, which are clipped exactly ([`super::disk`]).

use glam::{Vec2, Vec3};
use std::f64::consts::PI;

use super::disk::{self, ClippedTexel};
use super::texel::{clamp01, TexelPoint};

/// The direction at probe-plane point (x, y), in units of the disk radius with y up, clamped
/// onto the disk: the centre is +Z, radius ρ is polar angle πρ.
#[inline]
fn point_to_dir(x: f64, y: f64) -> Vec3 {
    let q = x.hypot(y);
    if q == 0.0 {
        return Vec3::Z;
    }
    let (st, ct) = (PI * q.min(1.0)).sin_cos();
    Vec3::new((st * x / q) as f32, (st * y / q) as f32, ct as f32)
}

/// Whole-image uv (v down) of a direction, on the closed disk.
pub(crate) fn dir_to_uv(d: Vec3) -> Vec2 {
    let (u, v) = uv64(d);
    Vec2::new(clamp01(u), clamp01(v))
}

/// (u, v) in f64 (v down), on the closed disk; f64 for the reason of [`super::latlong::uv64`].
pub(crate) fn uv64(d: Vec3) -> (f64, f64) {
    let (x, y, z) = (d.x as f64, d.y as f64, d.z as f64);
    let s = x.hypot(y);
    // atan2(s, z) is SPEC's acos(z) for a unit d, precise near ±Z where acos is ill-conditioned.
    let theta = s.atan2(z);
    let (ux, uy) = if s > 0.0 {
        // u = ½ + x·acos(z)/(2π s): the radius ½·θ/π along the unit vector (x, y)/s.
        let r = 0.5 * (theta / PI) / s;
        (x * r, y * r)
    } else if z < 0.0 {
        // Exactly −Z is the whole rim; SPEC's r = 0 (meant for +Z) would put it at the centre,
        // which is +Z's texel. Pick the rim point that −X-ward neighbours converge to.
        (-0.5, 0.0)
    } else {
        (0.0, 0.0)
    };
    (0.5 + ux, 0.5 - uy)
}

/// The unit direction at whole-image uv; None outside the disk.
pub(crate) fn uv_to_dir(uv: Vec2) -> Option<Vec3> {
    // The probe's +y is up, the image's v down.
    let (x, y) = (2.0 * (uv.x as f64 - 0.5), 2.0 * (0.5 - uv.y as f64));
    if x.hypot(y) > 1.0 {
        return None;
    }
    Some(point_to_dir(x, y))
}

/// |dω/d(u,v)| at whole-image uv: [`jacobian_rho`] of ρ = 2|uv − ½|.
pub(crate) fn jacobian(uv: Vec2) -> f32 {
    jacobian_rho(2.0 * (uv.x as f64 - 0.5).hypot(uv.y as f64 - 0.5)) as f32
}

/// 4π sin(πρ)/ρ for ρ ∈ [0,1] (limit 4π² at ρ = 0), 0 outside; sin(π(1−ρ)) keeps the rim precise.
pub(crate) fn jacobian_rho(rho: f64) -> f64 {
    if !(0.0..=1.0).contains(&rho) {
        return 0.0;
    }
    if rho < 1e-4 {
        // sin(πρ)/ρ = π(1 − (πρ)²/6 + …); the series avoids 0/0 at the centre.
        let x = PI * rho;
        return 4.0 * PI * PI * (1.0 - x * x / 6.0);
    }
    4.0 * PI * (PI * (1.0 - rho)).sin() / rho
}

/// The texel (floor(u·W), floor(v·H)), clamped, of a unit direction.
pub(crate) fn texel(d: Vec3, width: usize, height: usize) -> (usize, usize) {
    let p = texel_point(d, width, height);
    (p.x, p.y)
}

/// [`texel`] with the point's place inside the texel.
pub(crate) fn texel_point(d: Vec3, width: usize, height: usize) -> TexelPoint {
    let (u, v) = uv64(d);
    TexelPoint::of(u * width as f64, v * height as f64, width, height)
}

/// A square W×W light probe.
#[derive(Clone, Debug)]
pub(crate) struct Angular {
    width: usize,
    height: usize,
}

impl Angular {
    /// A W×H probe (square: W = H).
    pub fn new(width: usize, height: usize) -> Self {
        Angular { width, height }
    }

    /// Texel (x, y) as [x0, x0 + 1] × [y0, y0 + 1] in texel units about the disk's centre, and
    /// the disk's radius r in those units (rows run down).
    #[inline]
    fn texel_box(&self, x: usize, y: usize) -> (f64, f64, f64) {
        let r = self.width as f64 / 2.0;
        (x as f64 - r, y as f64 - self.height as f64 / 2.0, r)
    }

    /// Texel (x, y)'s neighbour at offset (dx, dy), if it is in the image and meets the disk's
    /// interior (texels outside the disk are never read).
    pub fn neighbour(&self, x: usize, y: usize, dx: i32, dy: i32) -> Option<(usize, usize)> {
        let (nx, ny) = (x as i64 + dx as i64, y as i64 + dy as i64);
        if nx < 0 || ny < 0 || nx >= self.width as i64 || ny >= self.height as i64 {
            return None;
        }
        let (nx, ny) = (nx as usize, ny as usize);
        let (x0, y0, r) = self.texel_box(nx, ny);
        (!disk::texel_outside(x0, x0 + 1.0, y0, y0 + 1.0, r)).then_some((nx, ny))
    }

    /// The solid angle of texel (x, y)'s part of the disk: 4×4 Gauss–Legendre of the Jacobian
    /// per piece; 0 outside the disk.
    pub fn texel_solid_angle(&self, x: usize, y: usize) -> f64 {
        let (w, h) = (self.width as f64, self.height as f64);
        let (x0, y0, r) = self.texel_box(x, y);
        let (x1, y1) = (x0 + 1.0, y0 + 1.0);
        // J per unit uv at a point given in texel units about the centre.
        let j = |px: f64, py: f64| jacobian_rho(px.hypot(py) / r);
        let per_uv = 1.0 / (w * h);
        if disk::texel_outside(x0, x1, y0, y1, r) {
            0.0
        } else if disk::texel_inside(x0, x1, y0, y1, r) {
            let mut s = 0.0;
            for (xi, wx) in disk::GAUSS4 {
                for (yi, wy) in disk::GAUSS4 {
                    s += wx * wy * 0.25 * j(x0 + 0.5 + 0.5 * xi, y0 + 0.5 + 0.5 * yi);
                }
            }
            s * per_uv
        } else {
            ClippedTexel::new(x0, x1, y0, y1, r).integrate(j) * per_uv
        }
    }

    /// The direction at in-texel coordinates `s` ∈ [0,1]² of texel (x, y), uniform over its
    /// part of the disk; None for a texel outside it.
    #[inline]
    pub fn point_in_texel(&self, x: usize, y: usize, s: Vec2) -> Option<Vec3> {
        let (sx, sy) = (s.x as f64, s.y as f64);
        let (x0, y0, r) = self.texel_box(x, y);
        let (px, py) = if disk::texel_inside(x0, x0 + 1.0, y0, y0 + 1.0, r) {
            (x0 + sx, y0 + sy)
        } else {
            ClippedTexel::new(x0, x0 + 1.0, y0, y0 + 1.0, r).sample(sx, sy)?
        };
        // Texel rows run down, the probe's y runs up.
        Some(point_to_dir(px / r, -py / r))
    }

    /// The solid-angle pdf at map-frame direction `d` in texel (x, y), chosen with probability
    /// `p` and sampled uniformly over its part of the disk: p / (area in uv) / J.
    pub fn pdf(&self, p: f64, d: Vec3, x: usize, y: usize) -> f64 {
        let (dx, dy, dz) = (d.x as f64, d.y as f64, d.z as f64);
        // ρ straight from the direction, not from an f32 uv: J ∝ 1 − ρ near the rim.
        let rho = dx.hypot(dy).atan2(dz) / PI;
        let jac = jacobian_rho(rho);
        if jac <= 0.0 {
            return 0.0;
        }
        let (x0, y0, r) = self.texel_box(x, y);
        let area = if disk::texel_inside(x0, x0 + 1.0, y0, y0 + 1.0, r) {
            1.0
        } else {
            ClippedTexel::new(x0, x0 + 1.0, y0, y0 + 1.0, r).area()
        };
        if area <= 0.0 {
            return 0.0;
        }
        // The texel's clipped area in uv is area/(W·H); p spreads uniformly over it.
        let (w, h) = (self.width as f64, self.height as f64);
        p * w * h / area / jac
    }
}
