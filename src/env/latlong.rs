//! The lat-long (equirectangular) mapping, as Mitsuba 3's `envmap` (SPEC section 3):
//! u = atan2(d.x, −d.z)/2π wrapped into [0,1), v = acos(d.y)/π; inverse φ = 2πu, θ = πv,
//! d = (sin φ sin θ, cos θ, −cos φ sin θ); |dω/d(u,v)| = 2π² sin θ.
//!
//! Within a texel, points are placed with φ uniform and cos θ uniform between the row's edges,
//! density ∝ |dω/d(u,v)|: the solid-angle pdf is then constant over the texel,
//! P(texel)/Ω(texel) with Ω = 2π/W·(cos θ₀ − cos θ₁) exact.

use glam::{Vec2, Vec3};
use std::f64::consts::PI;

use super::texel::{clamp01, TexelPoint};
use crate::fastmath;

/// The map-frame direction at azimuth φ and polar angle θ (given as cos θ and sin θ).
#[inline]
fn direction(phi: f64, cos_theta: f64, sin_theta: f64) -> Vec3 {
    let (sp, cp) = phi.sin_cos();
    Vec3::new((sp * sin_theta) as f32, cos_theta as f32, (-cp * sin_theta) as f32)
}

/// Whole-image uv of a direction, u ∈ [0,1) (the seam wraps), v clamped into [0,1).
pub(crate) fn dir_to_uv(d: Vec3) -> Vec2 {
    let (u, v) = uv64(d);
    // u can round to exactly 1 just below the seam; wrap it to the seam's other side.
    let mut uf = u as f32;
    if uf >= 1.0 {
        uf = 0.0;
    }
    Vec2::new(uf.max(0.0), clamp01(v))
}

/// (u, v) in f64, u ∈ [0,1), v ∈ [0,1]: texel lookups use these unrounded values so that a point
/// just inside a texel edge is not pushed across it by rounding to f32.
pub(crate) fn uv64(d: Vec3) -> (f64, f64) {
    let (x, y, z) = (d.x as f64, d.y as f64, d.z as f64);
    let mut u = x.atan2(-z) / (2.0 * PI);
    if u < 0.0 {
        u += 1.0;
    }
    if u >= 1.0 {
        u = 0.0;
    }
    // atan2 of (sin θ, cos θ) equals SPEC's acos(y) for a unit d, but stays precise at the poles
    // where acos of an f32 near ±1 loses most of its digits.
    let v = x.hypot(z).atan2(y) / PI;
    (u, v)
}

/// The unit direction at whole-image uv.
pub(crate) fn uv_to_dir(uv: Vec2) -> Vec3 {
    let (st, ct) = (PI * uv.y as f64).sin_cos();
    direction(2.0 * PI * uv.x as f64, ct, st)
}

/// |dω/d(u,v)| = 2π² sin(πv) (0 outside v ∈ [0,1]).
pub(crate) fn jacobian(uv: Vec2) -> f32 {
    if !(0.0..=1.0).contains(&uv.y) {
        return 0.0;
    }
    (2.0 * PI * PI * (PI * uv.y as f64).sin()) as f32
}

/// The texel (floor(u·W), floor(v·H)), clamped, of a unit direction, with u and v from
/// [`fastmath::atan2`]: within 4·10⁻⁷ rad of the exact angles, far inside the margin that keeps a
/// sample off its texel's edges, and the one rule every look-up and every sample's texel check
/// uses, so radiance, pdf and samples agree wherever the rounding puts an edge. Straight-line
/// f32 code (NaN goes to texel (0, 0)), so that a loop of look-ups has no branch to mispredict.
#[inline]
pub(crate) fn texel(d: Vec3, width: usize, height: usize) -> (usize, usize) {
    let p = texel_point(d, width, height);
    (p.x, p.y)
}

/// [`texel`] with the point's place inside the texel (the same arithmetic, so the same texel).
#[inline]
pub(crate) fn texel_point(d: Vec3, width: usize, height: usize) -> TexelPoint {
    let (x, y, fx, fy) = point_parts(d, width as u32, height as u32);
    TexelPoint { x: x as usize, y: y as usize, fx, fy }
}

/// [`texel_point`]'s column, row, fx and fy: straight-line f32 code, so that a loop of it over
/// separate arrays ([`texel_points`]) vectorises.
#[inline(always)]
fn point_parts(d: Vec3, width: u32, height: u32) -> (u32, u32, f32, f32) {
    let (x, y, z) = (d.x, d.y, d.z);
    let u = fastmath::atan2(x, -z) * (0.5 * std::f32::consts::FRAC_1_PI);
    let u = if u < 0.0 { u + 1.0 } else { u };
    let v = fastmath::atan2((x * x + z * z).sqrt(), y) * std::f32::consts::FRAC_1_PI;
    // `max` maps NaN to 0; `as` saturates; for non-negative values truncation is floor.
    let cell = |t: f32, n: u32| ((t * n as f32).max(0.0) as u32).min(n - 1);
    let (cx, cy) = (cell(u, width), cell(v, height));
    let frac = |t: f32, n: u32, c: u32| (t * n as f32 - c as f32).clamp(0.0, 1.0);
    (cx, cy, frac(u, width, cx), frac(v, height, cy))
}

/// Where many directions fall in a lat-long image, one array per field: `x[i]`, `y[i]`,
/// `fx[i]`, `fy[i]` are [`texel_point`] of the i-th map-frame direction and `cos_theta[i]` its y.
#[derive(Debug, Default)]
pub(crate) struct Points {
    pub x: Vec<u32>,
    pub y: Vec<u32>,
    pub fx: Vec<f32>,
    pub fy: Vec<f32>,
    pub cos_theta: Vec<f32>,
}

impl Points {
    /// Bytes per direction.
    pub const BYTES_PER_ITEM: usize = 5 * 4;

    /// The i-th point as a [`TexelPoint`].
    #[inline]
    pub fn get(&self, i: usize) -> TexelPoint {
        TexelPoint { x: self.x[i] as usize, y: self.y[i] as usize, fx: self.fx[i], fy: self.fy[i] }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.x.len()
    }
}

/// [`texel_point`] (bit for bit) and cos θ of `to_map · d` for every d in `dirs`, into `out`.
/// Why arrays: the arithmetic (two atan2, a square root) is much of a look-up's time, and over
/// separate arrays the compiler runs it four directions per SSE2 instruction; the same loop
/// writing one struct per point stays scalar and took 2.7× as long.
pub(crate) fn texel_points(dirs: &[Vec3], to_map: glam::Mat3, width: usize, height: usize, out: &mut Points) {
    let n = dirs.len();
    for v in [&mut out.x, &mut out.y] {
        v.clear();
        v.resize(n, 0);
    }
    for v in [&mut out.fx, &mut out.fy, &mut out.cos_theta] {
        v.clear();
        v.resize(n, 0.0);
    }
    let (w, h) = (width as u32, height as u32);
    let (xs, ys, fxs, fys, cs) =
        (&mut out.x[..n], &mut out.y[..n], &mut out.fx[..n], &mut out.fy[..n], &mut out.cos_theta[..n]);
    for i in 0..n {
        let d = to_map * dirs[i];
        (xs[i], ys[i], fxs[i], fys[i]) = point_parts(d, w, h);
        cs[i] = d.y;
    }
}

/// The unit direction at azimuth φ and polar cosine `ct` (f32, [`fastmath::sin_cos`]):
/// (sin φ sin θ, cos θ, −cos φ sin θ).
#[inline]
pub(crate) fn direction_f32(phi: f32, ct: f32) -> Vec3 {
    let st = ((1.0 - ct) * (1.0 + ct)).max(0.0).sqrt();
    let (sp, cp) = fastmath::sin_cos(phi);
    Vec3::new(sp * st, ct, -cp * st)
}

/// `dirs[i]` = (`to_world` · [`direction_f32`](φᵢ, cos θᵢ)) normalised, for the angles in
/// `phi` and `ct`. Why a loop of its own: over separate arrays the compiler runs the sine,
/// cosine and square roots four directions per SSE2 instruction (see [`texel_points`]).
pub(crate) fn directions_f32(phi: &[f32], ct: &[f32], to_world: glam::Mat3, dirs: &mut Vec<Vec3>) {
    let n = phi.len().min(ct.len());
    dirs.clear();
    dirs.resize(n, Vec3::ZERO);
    let (phi, ct, out) = (&phi[..n], &ct[..n], &mut dirs[..n]);
    for i in 0..n {
        out[i] = (to_world * direction_f32(phi[i], ct[i])).normalize();
    }
}

/// A W×H lat-long image: the cosines of its row edges and each row's texel solid angle.
#[derive(Clone, Debug)]
pub(crate) struct LatLong {
    width: usize,
    /// cos θ at each row edge, cos(π y/H) for y = 0..=H (saves two cos per sample).
    row_edge_cos: Vec<f64>,
    /// The exact solid angle of a texel in each row, 2π/W·(cos θ₀ − cos θ₁).
    row_solid_angle: Vec<f64>,
    /// Where each row's centre line θ = π(y + ½)/H falls in its in-texel y, the fraction
    /// (cos θ₀ − cos θ)/(cos θ₀ − cos θ₁): the middle nodes of a texel's bilinear placement.
    row_mid: Vec<f32>,
    /// 1/(cos θ₀ − cos θ₁) of each row.
    row_inv_span: Vec<f64>,
    /// (sin θ, cos θ) of each row's centre line θ = π(y + ½)/H.
    row_centre: Vec<(f32, f32)>,
    /// (sin φ, cos φ) of each column's centre φ = 2π(x + ½)/W.
    column_centre: Vec<(f32, f32)>,
    /// A bound on the angle from a texel's centre to any of its points, π/2H + π/W (along
    /// the meridian, then along the parallel, whose arc exceeds the great circle's), plus 10⁻⁴
    /// for the f32 rounding of the centres, of a rotated normal and of a computed direction.
    centre_margin: f32,
}

impl LatLong {
    /// The rows of a W×H image.
    pub fn new(width: usize, height: usize) -> Self {
        let row_edge_cos: Vec<f64> = (0..=height).map(|y| (PI * y as f64 / height as f64).cos()).collect();
        let row_solid_angle = row_edge_cos.windows(2).map(|c| 2.0 * PI / width as f64 * (c[0] - c[1])).collect();
        let row_mid = (0..height)
            .map(|y| {
                let (c0, c1) = (row_edge_cos[y], row_edge_cos[y + 1]);
                ((c0 - (PI * (y as f64 + 0.5) / height as f64).cos()) / (c0 - c1)) as f32
            })
            .collect();
        let row_inv_span = row_edge_cos.windows(2).map(|c| 1.0 / (c[0] - c[1])).collect();
        let sin_cos = |a: f64| (a.sin() as f32, a.cos() as f32);
        let row_centre = (0..height).map(|y| sin_cos(PI * (y as f64 + 0.5) / height as f64)).collect();
        let column_centre = (0..width).map(|x| sin_cos(2.0 * PI * (x as f64 + 0.5) / width as f64)).collect();
        let centre_margin = (PI / (2.0 * height as f64) + PI / width as f64 + 1e-4) as f32;
        LatLong {
            width,
            row_edge_cos,
            row_solid_angle,
            row_mid,
            row_inv_span,
            row_centre,
            column_centre,
            centre_margin,
        }
    }

    /// Whether every direction d of texel (x, y) has d·n < 0, for a map-frame normal `n` of any
    /// length: true when the centre c has n·c < −δ·|n| (δ the centre margin), since
    /// n̂·d ≤ n̂·c + |d − c| ≤ n̂·c + δ. False says nothing (a NaN n gives false).
    #[inline]
    pub fn texel_below(&self, x: usize, y: usize, n: Vec3) -> bool {
        let ((st, ct), (sp, cp)) = (self.row_centre[y], self.column_centre[x]);
        let c = Vec3::new(sp * st, ct, -cp * st);
        n.dot(c) < -self.centre_margin * n.length()
    }

    /// The solid angle of any texel of row `y`.
    #[inline]
    pub fn texel_solid_angle(&self, y: usize) -> f64 {
        self.row_solid_angle[y]
    }

    /// cos θ₀ − cos θ₁ of row `y`: how far apart its edges are.
    #[inline]
    pub fn row_span(&self, y: usize) -> f64 {
        self.row_edge_cos[y] - self.row_edge_cos[y + 1]
    }

    /// The in-texel y of row `y`'s centre line (see `row_mid`), in (0, 1); ½ away from the poles.
    #[inline]
    pub fn row_mid(&self, y: usize) -> f32 {
        self.row_mid[y]
    }

    /// The in-texel y ∈ [0,1] of a point with cos θ = `cos_theta` in row `y`: the inverse of
    /// [`LatLong::point_in_texel`]'s cos θ = cos θ₀ + s_y (cos θ₁ − cos θ₀).
    #[inline]
    pub fn in_texel_y(&self, y: usize, cos_theta: f32) -> f32 {
        (((self.row_edge_cos[y] - cos_theta as f64) * self.row_inv_span[y]) as f32).clamp(0.0, 1.0)
    }

    /// The direction at in-texel coordinates `s` ∈ [0,1]² of texel (x, y): φ uniform across
    /// the texel, cos θ uniform between its row's edges.
    #[inline]
    pub fn point_in_texel(&self, x: usize, y: usize, s: Vec2) -> Vec3 {
        let phi = 2.0 * PI * (x as f64 + s.x as f64) / self.width as f64;
        let (c0, c1) = (self.row_edge_cos[y], self.row_edge_cos[y + 1]);
        // cos θ uniform over the row: density ∝ sin θ ∝ |dω/d(u,v)| within the texel.
        let ct = c0 + s.y as f64 * (c1 - c0);
        let st = ((1.0 - ct) * (1.0 + ct)).max(0.0).sqrt();
        direction(phi, ct, st)
    }

    /// [`LatLong::point_in_texel`] in f32 ([`fastmath::sin_cos`]), for points at least 2 % of the
    /// texel inside its edges in a row whose cos θ span is at least 10⁻⁴: their f32 rounding
    /// (a few 10⁻⁷) cannot move them out of the texel.
    #[inline]
    pub fn point_in_texel_f32(&self, x: usize, y: usize, s: Vec2) -> Vec3 {
        let (phi, ct) = self.angles_in_texel_f32(x, y, s);
        direction_f32(phi, ct)
    }

    /// (φ, cos θ) of [`LatLong::point_in_texel_f32`]'s point, which [`direction_f32`] turns
    /// into the direction: split so that the trigonometry can run over arrays.
    #[inline]
    pub fn angles_in_texel_f32(&self, x: usize, y: usize, s: Vec2) -> (f32, f32) {
        let phi = std::f32::consts::TAU * ((x as f32 + s.x) / self.width as f32);
        let (c0, c1) = (self.row_edge_cos[y] as f32, self.row_edge_cos[y + 1] as f32);
        (phi, c0 + s.y * (c1 - c0))
    }

    /// The solid-angle pdf in texel row `y` of a texel chosen with probability `p`: P/Ω.
    #[inline]
    pub fn pdf(&self, p: f64, y: usize) -> f64 {
        p / self.row_solid_angle[y]
    }

    /// Texel (x, y)'s neighbour at offset (dx, dy): columns wrap across the seam, rows clamp at
    /// the poles.
    #[inline]
    pub fn neighbour(&self, x: usize, y: usize, dx: i32, dy: i32) -> (usize, usize) {
        let (w, h) = (self.width, self.row_solid_angle.len());
        // Offsets are −1, 0 or 1: a wrap or a clamp is one comparison, no division.
        let nx = match dx {
            ..=-1 => {
                if x == 0 {
                    w - 1
                } else {
                    x - 1
                }
            }
            0 => x,
            _ => {
                if x + 1 >= w {
                    0
                } else {
                    x + 1
                }
            }
        };
        let ny = match dy {
            ..=-1 => y.saturating_sub(1),
            0 => y,
            _ => (y + 1).min(h - 1),
        };
        (nx, ny)
    }

    /// Bytes of the row tables.
    pub fn memory_bytes(&self) -> usize {
        (self.row_edge_cos.len() + self.row_solid_angle.len()) * 8
            + self.row_mid.len() * 4
            + self.row_inv_span.len() * 8
            + (self.row_centre.len() + self.column_centre.len()) * 8
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn texels_agree_with_the_exact_angles_away_from_edges() {
        // Directions at texel centres and a tenth of a texel inside every corner, 64×32.
        let (w, h) = (64, 32);
        for y in 0..h {
            for x in 0..w {
                for (fx, fy) in [(0.5, 0.5), (0.1, 0.1), (0.9, 0.1), (0.1, 0.9), (0.9, 0.9)] {
                    let uv = Vec2::new((x as f32 + fx) / w as f32, (y as f32 + fy) / h as f32);
                    assert_eq!(texel(uv_to_dir(uv), w, h), (x, y), "{uv}");
                }
            }
        }
    }

    #[test]
    fn a_texel_below_a_normal_has_every_point_below_it() {
        // Normals tilted so that the horizon cuts through texels of every row; a grid of points
        // over each texel, its edges and corners included (f64 and f32 directions). The test
        // must cull texels, and some just below the horizon (within 3 margins of it).
        for (w, h) in [(8, 4), (64, 32), (1024, 512)] {
            let rows = LatLong::new(w, h);
            let (mut culled, mut near) = (0, 0);
            for k in 0..24 {
                let a = k as f32 * 0.37;
                let n = Vec3::new(a.sin() * 0.8, (a * 1.7).cos(), a.cos() * 0.6) * (0.5 + k as f32 * 0.1);
                let n_hat = n.normalize();
                let step = (w / 64).max(1);
                for y in 0..h {
                    for x in (0..w).step_by(step) {
                        if !rows.texel_below(x, y, n) {
                            continue;
                        }
                        culled += 1;
                        let mut highest = f32::NEG_INFINITY;
                        for i in 0..=4 {
                            for j in 0..=4 {
                                let s = Vec2::new(i as f32 / 4.0, j as f32 / 4.0);
                                let d = rows.point_in_texel(x, y, s);
                                assert!(d.dot(n) < 0.0, "{w}×{h} texel ({x}, {y}) n = {n}: {d} is above");
                                if (0.02..=0.98).contains(&s.x) && (0.02..=0.98).contains(&s.y) {
                                    assert!(rows.point_in_texel_f32(x, y, s).dot(n) < 0.0);
                                }
                                highest = highest.max(d.dot(n_hat));
                            }
                        }
                        near += (highest > -3.0 * rows.centre_margin) as usize;
                    }
                }
            }
            assert!(culled > 0 && near > 0, "{w}×{h}: {culled} texels culled, {near} near the horizon");
        }
    }
}
