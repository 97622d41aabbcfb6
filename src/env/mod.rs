//! Environment maps: loading, mappings, lookups and luminance importance sampling (SPEC section 3).
//!
//! An [`Environment`] is a piecewise-constant radiance function on the sphere: the texel that a
//! direction falls in (nearest-texel lookup), times `scale`, after the direction is rotated into
//! the map frame by d_map = R_y(rotate_deg)·d (the right-handed rotation about +Y, glam's
//! `Mat3::from_rotation_y`). So a map loaded with rotation DEG shows in world direction
//! R_y(−DEG)·d what the unrotated map shows in d.
//!
//! Importance sampling picks a texel from a [`Distribution2D`] whose weights are luminance × the
//! texel's solid angle, then a point inside the texel:
//! - `latlong`: φ uniform across the texel and cos θ uniform between its row's edges, i.e. density
//!   ∝ |dω/d(u,v)| inside the texel. The solid-angle pdf is then constant over the texel,
//!   P(texel)/Ω(texel) with Ω = 2π/W·(cos θ₀ − cos θ₁) exact, so Y(L)/pdf equals the map's
//!   luminance integral Σ Y·Ω for every sample: finite at the poles, exact for a constant map.
//! - `angular` and `cube`: uniform in uv inside the texel (for angular, inside the texel's part
//!   of the disk: rim texels are clipped analytically and sampled exactly uniformly there). The
//!   pdf is p(u,v)/|dω/d(u,v)|, so Y(L)/pdf = Σ · J(u,v)/J̄(texel): within a texel it varies by
//!   the spread of the Jacobian there (≈ 1 ± 1/S on the cube; up to a few × at the probe rim,
//!   where J → 0 and the pdf grows without bound while L/pdf → 0).
//!
//! The uniform environment ([`Environment::uniform`], SPEC's furnace default) is a 1×1 lat-long
//! map, so it is sampled uniformly over the sphere with pdf 1/4π by the same code.

pub(crate) mod disk;
pub mod load;
pub mod mapping;

pub use mapping::Mapping;

use crate::error::{Error, Result};
use crate::sampling::Distribution2D;
use crate::{luminance, Rgb};
use disk::ClippedTexel;
use glam::{Mat3, Vec2, Vec3};
use mapping::{angular_jacobian_rho, cube_face, cube_jacobian_ab, Face};
use std::f64::consts::PI;
use std::path::Path;

/// A direction drawn from an environment's importance-sampling distribution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnvSample {
    /// Unit direction in world space (towards the environment).
    pub dir: Vec3,
    /// Radiance arriving from `dir` (= `Environment::radiance(dir)`, scale applied).
    pub radiance: Rgb,
    /// Density of `dir` per unit solid angle (= `Environment::pdf(dir)` > 0).
    pub pdf: f32,
}

/// One texel: its radiance and, for latlong maps (whose pdf is constant over a texel), its
/// solid-angle pdf, side by side so that a lookup of both costs one cache miss.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(16))]
struct Texel {
    /// Radiance with `scale` applied.
    radiance: Rgb,
    /// latlong: `pdf_in_map_frame` of this texel (0 when unsampled); other mappings: unused (0).
    pdf: f32,
}

/// An environment map with its mapping, scale, rotation and (when lit) sampling distribution.
#[derive(Clone, Debug)]
pub struct Environment {
    width: usize,
    height: usize,
    mapping: Mapping,
    /// Row-major texels with `scale` already applied.
    texels: Vec<Texel>,
    /// World → map frame: R_y(rotate_deg).
    to_map: Mat3,
    /// Map → world frame: R_y(−rotate_deg).
    to_world: Mat3,
    /// Luminance × solid angle per texel; `None` when the map is black.
    dist: Option<Distribution2D>,
    /// latlong only: the exact solid angle of a texel in each row, 2π/W·(cos θ₀ − cos θ₁).
    row_solid_angle: Vec<f64>,
    /// latlong only: cos θ at each row edge, cos(π y/H) for y = 0..=H (saves two cos per sample).
    row_edge_cos: Vec<f64>,
    /// Σ Y(texel)·Ω(texel) with scale applied: the map's luminance integral over the sphere.
    luminance_integral: f64,
}

impl Environment {
    /// A constant environment of `radiance` in every direction (SPEC's default is radiance 1).
    ///
    /// It is a 1×1 lat-long map, so it samples the sphere uniformly (pdf 1/4π) unless black.
    /// Negative or non-finite channels are treated as 0.
    pub fn uniform(radiance: Rgb) -> Self {
        let clean = |c: f32| if c.is_finite() && c > 0.0 { c } else { 0.0 };
        let texel = Rgb::new(clean(radiance.x), clean(radiance.y), clean(radiance.z));
        let mut env = Environment {
            width: 1,
            height: 1,
            mapping: Mapping::LatLong,
            texels: vec![Texel { radiance: texel, pdf: 0.0 }],
            to_map: Mat3::IDENTITY,
            to_world: Mat3::IDENTITY,
            dist: None,
            row_solid_angle: vec![4.0 * PI],
            row_edge_cos: vec![1.0, -1.0],
            luminance_integral: 0.0,
        };
        let w = luminance(texel) as f64 * 4.0 * PI;
        if w > 0.0 {
            // A single positive weight cannot be rejected; if it were, the map is merely unsampled.
            env.dist = Distribution2D::new(&[w as f32], 1, 1).ok();
            env.luminance_integral = w;
            env.texels[0].pdf = env.pdf_in_map_frame(Vec3::Y, 0, 0);
        }
        env
    }

    /// Reads `path` (`.hdr` or `.exr`) as a map with `mapping`, `scale` and `rotate_deg`.
    ///
    /// Negative or non-finite texels are an input error unless `sanitize`, which zeroes the bad
    /// channels; the second value is the number of texels so changed. Every error names the file.
    pub fn load(
        path: &Path,
        mapping: Mapping,
        scale: f32,
        rotate_deg: f32,
        sanitize: bool,
    ) -> Result<(Environment, usize)> {
        let mut img = load::read_image(path)?;
        check_shape(Some(path), img.width, img.height, mapping)?;
        let what = path.display().to_string();
        let zeroed = load::check_texels(&mut img.texels, img.width, sanitize, &what)?;
        let env = Self::build(Some(path), img.width, img.height, img.texels, mapping, scale, rotate_deg)?;
        Ok((env, zeroed))
    }

    /// A map from row-major `texels` (`width·height`, row 0 at the top); errors as for `load`
    /// (a bad texel is always an error here: sanitize before calling).
    pub fn from_texels(
        width: usize,
        height: usize,
        texels: Vec<Rgb>,
        mapping: Mapping,
        scale: f32,
        rotate_deg: f32,
    ) -> Result<Self> {
        Self::build(None, width, height, texels, mapping, scale, rotate_deg)
    }

    fn build(
        path: Option<&Path>,
        width: usize,
        height: usize,
        mut texels: Vec<Rgb>,
        mapping: Mapping,
        scale: f32,
        rotate_deg: f32,
    ) -> Result<Self> {
        let err = |what: String| match path {
            Some(p) => Error::file(p, what),
            None => Error::input(format!("environment map: {what}")),
        };
        check_shape(path, width, height, mapping)?;
        if texels.len() != width * height {
            return Err(err(format!("{} texels given for a {width}×{height} map", texels.len())));
        }
        if !(scale.is_finite() && scale >= 0.0) {
            return Err(err(format!("environment scale must be finite and ≥ 0, got {scale}")));
        }
        if !rotate_deg.is_finite() {
            return Err(err(format!("environment rotation must be finite, got {rotate_deg}")));
        }
        let what = path.map_or("environment map".to_string(), |p| p.display().to_string());
        load::check_texels(&mut texels, width, false, &what)?;
        if scale != 1.0 {
            for t in &mut texels {
                *t *= scale;
            }
            if texels.iter().any(|t| !t.is_finite()) {
                return Err(err(format!("scale {scale} makes some texels overflow to infinity")));
            }
        }
        let to_map = Mat3::from_rotation_y(rotate_deg.to_radians());
        let mut env = Environment {
            width,
            height,
            mapping,
            texels: texels.iter().map(|&radiance| Texel { radiance, pdf: 0.0 }).collect(),
            to_map,
            to_world: to_map.transpose(),
            dist: None,
            row_solid_angle: Vec::new(),
            row_edge_cos: Vec::new(),
            luminance_integral: 0.0,
        };
        if mapping == Mapping::LatLong {
            env.row_edge_cos = (0..=height).map(|y| (PI * y as f64 / height as f64).cos()).collect();
            env.row_solid_angle =
                env.row_edge_cos.windows(2).map(|c| 2.0 * PI / width as f64 * (c[0] - c[1])).collect();
        }
        let mut weights = vec![0f32; width * height];
        let mut total = 0.0f64;
        for y in 0..height {
            for x in 0..width {
                let i = y * width + x;
                let lum = luminance(texels[i]) as f64;
                if lum <= 0.0 {
                    continue;
                }
                let w = lum * env.texel_solid_angle(x, y);
                weights[i] = w as f32;
                total += weights[i] as f64;
            }
        }
        if total > 0.0 && total.is_finite() {
            env.dist = Some(
                Distribution2D::new(&weights, width, height)
                    .map_err(|e| Error::internal(format!("environment sampling distribution: {e}")))?,
            );
            env.luminance_integral = total;
            if mapping == Mapping::LatLong {
                for y in 0..height {
                    for x in 0..width {
                        env.texels[y * width + x].pdf = env.pdf_in_map_frame(Vec3::Y, x, y);
                    }
                }
            }
        }
        Ok(env)
    }

    /// The solid angle of texel (x, y)'s valid part: exact for latlong and cube, 4×4
    /// Gauss–Legendre per piece for angular; 0 outside the disk or the cross.
    fn texel_solid_angle(&self, x: usize, y: usize) -> f64 {
        let (w, h) = (self.width as f64, self.height as f64);
        match self.mapping {
            Mapping::LatLong => self.row_solid_angle[y],
            Mapping::Cube => {
                let s = self.width / 4;
                if Face::at_cell(x / s, y / s).is_none() {
                    return 0.0;
                }
                let (cx, cy) = ((x % s) as f64, (y % s) as f64);
                let sf = s as f64;
                let a0 = -1.0 + 2.0 * cx / sf;
                let a1 = -1.0 + 2.0 * (cx + 1.0) / sf;
                let b1 = 1.0 - 2.0 * cy / sf;
                let b0 = 1.0 - 2.0 * (cy + 1.0) / sf;
                // Solid angle of [0,a]×[0,b] on the plane at distance 1 is atan(ab/√(1+a²+b²)).
                let f = |a: f64, b: f64| (a * b / (1.0 + a * a + b * b).sqrt()).atan();
                (f(a1, b1) - f(a0, b1) - f(a1, b0) + f(a0, b0)).max(0.0)
            }
            Mapping::Angular => {
                let r = w / 2.0;
                let (x0, y0) = (x as f64 - r, y as f64 - h / 2.0);
                let (x1, y1) = (x0 + 1.0, y0 + 1.0);
                // J per unit uv at a point given in texel units about the centre.
                let j = |px: f64, py: f64| angular_jacobian_rho(px.hypot(py) / r);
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
        }
    }

    /// Radiance from world direction `dir`: the texel it falls in after d_map = R_y(rotate)·dir,
    /// times scale.
    pub fn radiance(&self, dir: Vec3) -> Rgb {
        if let Some(t) = self.constant() {
            return t.radiance;
        }
        let d = self.to_map * dir;
        let (x, y) = self.mapping.texel(d, self.width, self.height);
        self.texels[y * self.width + x].radiance
    }

    /// Draws a direction with density [`Environment::pdf`] from two uniforms in [0,1)²;
    /// `None` if the map has no distribution or the sample has weight zero (measure-zero edges).
    pub fn sample(&self, u: Vec2) -> Option<EnvSample> {
        let dist = self.dist.as_ref()?;
        let ((x, y), _, s) = dist.sample_discrete(u);
        // Fast path (lat-long): a point well inside its texel cannot round into a neighbour, so
        // the look-up below would only confirm (x, y); its pdf depends on the texel alone. The
        // margin covers f32 rounding of the direction: the row's cos θ span must dwarf one ulp.
        if self.mapping == Mapping::LatLong && self.row_edge_cos.len() == self.height + 1 {
            const MARGIN: f32 = 0.02;
            let span = self.row_edge_cos[y] - self.row_edge_cos[y + 1];
            let inside = |t: f32| (MARGIN..=1.0 - MARGIN).contains(&t);
            if inside(s.x) && inside(s.y) && span >= 1e-4 {
                // The texel first: its cache miss then overlaps with the direction's trigonometry.
                let t = self.texels[y * self.width + x];
                let dir = (self.to_world * self.point_in_texel(x, y, s)?).normalize();
                return (t.pdf > 0.0 && t.pdf.is_finite()).then_some(EnvSample {
                    dir,
                    radiance: t.radiance,
                    pdf: t.pdf,
                });
            }
        }
        // A point within ~1 ulp of a texel edge can land in the neighbouring texel once it is a
        // rounded f32 direction (and rotated). Then pull it towards the texel's centre by 2⁻²⁰,
        // then 2⁻¹⁰ of the texel: a deformation of measure ~10⁻⁷ that keeps the sample, its
        // radiance and its pdf on the texel that was chosen.
        let mut found = None;
        for shrink in [0.0, 1.0 / 1048576.0, 1.0 / 1024.0] {
            let s = Vec2::splat(0.5) + (s - Vec2::splat(0.5)) * (1.0 - shrink);
            let dir = (self.to_world * self.point_in_texel(x, y, s)?).normalize();
            let d_map = self.to_map * dir;
            let texel = self.mapping.texel(d_map, self.width, self.height);
            found = Some((dir, d_map, texel));
            if texel == (x, y) {
                break;
            }
        }
        let (dir, d_map, (tx, ty)) = found?;
        // The pdf and radiance come from the same lookup as for any other direction, so that
        // pdf(sample.dir) == sample.pdf holds bit for bit.
        let pdf = self.pdf_in_map_frame(d_map, tx, ty);
        if !(pdf > 0.0 && pdf.is_finite()) {
            return None;
        }
        Some(EnvSample { dir, radiance: self.texels[ty * self.width + tx].radiance, pdf })
    }

    /// The map-frame direction at in-texel coordinates `s` ∈ [0,1]² of texel (x, y), placed with
    /// the within-texel density described in the module docs.
    fn point_in_texel(&self, x: usize, y: usize, s: Vec2) -> Option<Vec3> {
        let (sx, sy) = (s.x as f64, s.y as f64);
        let (w, h) = (self.width as f64, self.height as f64);
        Some(match self.mapping {
            Mapping::LatLong => {
                let phi = 2.0 * PI * (x as f64 + sx) / w;
                let (c0, c1) = match self.row_edge_cos.get(y..y + 2) {
                    Some(&[a, b]) => (a, b),
                    _ => ((PI * y as f64 / h).cos(), (PI * (y + 1) as f64 / h).cos()),
                };
                // cos θ uniform over the row: density ∝ sin θ ∝ |dω/d(u,v)| within the texel.
                let ct = c0 + sy * (c1 - c0);
                let st = ((1.0 - ct) * (1.0 + ct)).max(0.0).sqrt();
                let (sp, cp) = phi.sin_cos();
                Vec3::new((sp * st) as f32, ct as f32, (-cp * st) as f32)
            }
            Mapping::Cube => {
                let sz = self.width / 4;
                let face = Face::at_cell(x / sz, y / sz)?;
                let sf = sz as f64;
                let a = -1.0 + 2.0 * ((x % sz) as f64 + sx) / sf;
                let b = 1.0 - 2.0 * ((y % sz) as f64 + sy) / sf;
                face.ab_to_dir(a, b)
            }
            Mapping::Angular => {
                let r = w / 2.0;
                let (x0, y0) = (x as f64 - r, y as f64 - h / 2.0);
                let (px, py) = if disk::texel_inside(x0, x0 + 1.0, y0, y0 + 1.0, r) {
                    (x0 + sx, y0 + sy)
                } else {
                    ClippedTexel::new(x0, x0 + 1.0, y0, y0 + 1.0, r).sample(sx, sy)?
                };
                // Texel rows run down, the probe's y runs up.
                angular_point_to_dir(px / r, -py / r)
            }
        })
    }

    /// Density of [`Environment::sample`] per unit solid angle at world direction `dir`:
    /// p(u,v)/|dω/d(u,v)| (latlong: P(texel)/Ω(texel)); 0 without a distribution.
    pub fn pdf(&self, dir: Vec3) -> f32 {
        if self.dist.is_none() {
            return 0.0;
        }
        self.radiance_pdf(dir).1
    }

    /// (`radiance(dir)`, `pdf(dir)`) from one texel lookup: what an escaping BRDF-sampled ray
    /// needs for its MIS weight.
    #[inline]
    pub fn radiance_pdf(&self, dir: Vec3) -> (Rgb, f32) {
        if let Some(t) = self.constant() {
            return (t.radiance, if self.dist.is_none() { 0.0 } else { t.pdf });
        }
        let d = self.to_map * dir;
        let (x, y) = self.mapping.texel(d, self.width, self.height);
        let t = self.texels[y * self.width + x];
        if self.dist.is_none() {
            (t.radiance, 0.0)
        } else if self.mapping == Mapping::LatLong {
            (t.radiance, t.pdf)
        } else {
            (t.radiance, self.pdf_in_map_frame(d, x, y))
        }
    }

    /// The one texel of a 1×1 lat-long map (the uniform sky), whose radiance and pdf are the
    /// same in every direction, so a look-up needs no trigonometry.
    #[inline]
    fn constant(&self) -> Option<Texel> {
        (self.texels.len() == 1 && self.mapping == Mapping::LatLong).then(|| self.texels[0])
    }

    /// The pdf at map-frame direction `d`, which lies in texel (x, y).
    fn pdf_in_map_frame(&self, d: Vec3, x: usize, y: usize) -> f32 {
        let Some(dist) = self.dist.as_ref() else {
            return 0.0;
        };
        let p = dist.pmf_f64(x, y);
        if p <= 0.0 {
            return 0.0;
        }
        let (w, h) = (self.width as f64, self.height as f64);
        let pdf = match self.mapping {
            Mapping::LatLong => p / self.row_solid_angle[y],
            Mapping::Cube => {
                let (_, a, b) = cube_face(d);
                p * w * h / (48.0 * cube_jacobian_ab(a, b))
            }
            Mapping::Angular => {
                let (dx, dy, dz) = (d.x as f64, d.y as f64, d.z as f64);
                // ρ straight from the direction, not from an f32 uv: J ∝ 1 − ρ near the rim.
                let rho = dx.hypot(dy).atan2(dz) / PI;
                let jac = angular_jacobian_rho(rho);
                if jac <= 0.0 {
                    return 0.0;
                }
                let r = w / 2.0;
                let (x0, y0) = (x as f64 - r, y as f64 - h / 2.0);
                let area = if disk::texel_inside(x0, x0 + 1.0, y0, y0 + 1.0, r) {
                    1.0
                } else {
                    ClippedTexel::new(x0, x0 + 1.0, y0, y0 + 1.0, r).area()
                };
                if area <= 0.0 {
                    return 0.0;
                }
                // The texel's clipped area in uv is area/(W·H); p spreads uniformly over it.
                p * w * h / area / jac
            }
        };
        pdf as f32
    }

    /// Whether the map can be importance sampled (its total luminance is > 0).
    pub fn has_distribution(&self) -> bool {
        self.dist.is_some()
    }

    /// Image width in texels (1 for a uniform environment).
    pub fn width(&self) -> usize {
        self.width
    }

    /// Image height in texels (1 for a uniform environment).
    pub fn height(&self) -> usize {
        self.height
    }

    /// The mapping (`LatLong` for a uniform environment).
    pub fn mapping(&self) -> Mapping {
        self.mapping
    }

    /// ∫ Y(L) dω of the map, Σ Y(texel)·Ω(texel) with scale applied (0 when black); every
    /// latlong sample has Y(radiance)/pdf equal to it.
    pub fn luminance_integral(&self) -> f64 {
        self.luminance_integral
    }

    /// Bytes held: texels (16 each: radiance and pdf) plus the distribution's f64 CDFs ((W+1)·H + H + 1 entries).
    pub fn memory_bytes(&self) -> usize {
        let texels = self.texels.len() * std::mem::size_of::<Texel>();
        let rows = (self.row_solid_angle.len() + self.row_edge_cos.len()) * 8;
        let dist = if self.dist.is_some() {
            ((self.width + 1) * self.height + self.height + 1) * 8 + self.height * 4 * std::mem::size_of::<usize>()
        } else {
            0
        };
        std::mem::size_of::<Self>() + texels + rows + dist
    }
}

/// Direction at probe-plane point (x, y) in units of the disk radius (y up), clamped onto the disk.
fn angular_point_to_dir(x: f64, y: f64) -> Vec3 {
    let q = x.hypot(y);
    if q == 0.0 {
        return Vec3::Z;
    }
    let (st, ct) = (PI * q.min(1.0)).sin_cos();
    Vec3::new((st * x / q) as f32, (st * y / q) as f32, ct as f32)
}

/// The shape each mapping needs: cube W = 4S, H = 3S; angular square; any non-empty latlong.
fn check_shape(path: Option<&Path>, width: usize, height: usize, mapping: Mapping) -> Result<()> {
    let problem = if width == 0 || height == 0 {
        Some("has no texels".to_string())
    } else {
        match mapping {
            Mapping::Cube if !width.is_multiple_of(4) || !height.is_multiple_of(3) || width / 4 != height / 3 => {
                Some("is not a 4:3 horizontal cross (cube maps need width = 4S, height = 3S)".to_string())
            }
            Mapping::Angular if width != height => Some("is not square (angular light probes are square)".to_string()),
            _ => None,
        }
    };
    match problem {
        None => Ok(()),
        Some(p) => {
            let what = format!("{width}×{height} {} map {p}", mapping.name());
            Err(match path {
                Some(path) => Error::file(path, what),
                None => Error::input(format!("environment map: {what}")),
            })
        }
    }
}

#[cfg(test)]
mod tests;
