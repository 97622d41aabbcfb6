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

pub(crate) mod angular;
pub(crate) mod cube;
pub(crate) mod disk;
pub(crate) mod latlong;
pub mod load;
pub mod mapping;

pub use mapping::Mapping;

use crate::error::{Error, Result};
use crate::sampling::Distribution2D;
use crate::{luminance, Rgb};
use glam::{Mat3, Vec2, Vec3};
use load::Image;
use mapping::Layout;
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

/// Where a map sits on the sphere: its mapping, radiance scale and rotation about +Y.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Placement {
    mapping: Mapping,
    scale: f32,
    rotate_deg: f32,
}

/// An environment map with its mapping, scale, rotation and (when lit) sampling distribution.
#[derive(Clone, Debug)]
pub struct Environment {
    width: usize,
    height: usize,
    mapping: Mapping,
    /// The mapping at this image's size: texel solid angles, points in texels, pdfs.
    layout: Layout,
    /// Row-major texels with `scale` already applied.
    texels: Vec<Texel>,
    /// World → map frame: R_y(rotate_deg).
    to_map: Mat3,
    /// Map → world frame: R_y(−rotate_deg).
    to_world: Mat3,
    /// Luminance × solid angle per texel; `None` when the map is black.
    dist: Option<Distribution2D>,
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
            layout: Layout::new(Mapping::LatLong, 1, 1),
            texels: vec![Texel { radiance: texel, pdf: 0.0 }],
            to_map: Mat3::IDENTITY,
            to_world: Mat3::IDENTITY,
            dist: None,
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
        let env = Self::build(Some(path), img, Placement { mapping, scale, rotate_deg })?;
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
        Self::build(None, Image { width, height, texels }, Placement { mapping, scale, rotate_deg })
    }

    /// The map of `image` (from `source`, for messages) placed as `placement` says, with its
    /// sampling distribution when it has any light.
    fn build(source: Option<&Path>, image: Image, placement: Placement) -> Result<Self> {
        let Image { width, height, texels } = image;
        let texels = checked_texels(source, width, height, texels, placement)?;
        let to_map = Mat3::from_rotation_y(placement.rotate_deg.to_radians());
        let mut env = Environment {
            width,
            height,
            mapping: placement.mapping,
            layout: Layout::new(placement.mapping, width, height),
            texels: texels.iter().map(|&radiance| Texel { radiance, pdf: 0.0 }).collect(),
            to_map,
            to_world: to_map.transpose(),
            dist: None,
            luminance_integral: 0.0,
        };
        let (weights, total) = env.sampling_weights();
        if total > 0.0 && total.is_finite() {
            env.dist = Some(
                Distribution2D::new(&weights, width, height)
                    .map_err(|e| Error::internal(format!("environment sampling distribution: {e}")))?,
            );
            env.luminance_integral = total;
            if env.mapping == Mapping::LatLong {
                for y in 0..height {
                    for x in 0..width {
                        env.texels[y * width + x].pdf = env.pdf_in_map_frame(Vec3::Y, x, y);
                    }
                }
            }
        }
        Ok(env)
    }

    /// Each texel's weight, luminance × the solid angle of its valid part (row-major), and their
    /// sum as the f32 weights add up.
    fn sampling_weights(&self) -> (Vec<f32>, f64) {
        let mut weights = vec![0f32; self.width * self.height];
        let mut total = 0.0f64;
        for y in 0..self.height {
            for x in 0..self.width {
                let i = y * self.width + x;
                let lum = luminance(self.texels[i].radiance) as f64;
                if lum <= 0.0 {
                    continue;
                }
                weights[i] = (lum * self.layout.texel_solid_angle(x, y)) as f32;
                total += weights[i] as f64;
            }
        }
        (weights, total)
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
        if let Layout::LatLong(rows) = &self.layout {
            const MARGIN: f32 = 0.02;
            let inside = |t: f32| (MARGIN..=1.0 - MARGIN).contains(&t);
            if inside(s.x) && inside(s.y) && rows.row_span(y) >= 1e-4 {
                // The texel first: its cache miss then overlaps with the direction's trigonometry.
                let t = self.texels[y * self.width + x];
                let dir = (self.to_world * rows.point_in_texel(x, y, s)).normalize();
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
            let dir = (self.to_world * self.layout.point_in_texel(x, y, s)?).normalize();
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
        self.layout.pdf(p, d, x, y) as f32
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
        let dist = if self.dist.is_some() {
            ((self.width + 1) * self.height + self.height + 1) * 8 + self.height * 4 * std::mem::size_of::<usize>()
        } else {
            0
        };
        std::mem::size_of::<Self>() + texels + self.layout.memory_bytes() + dist
    }
}

/// The texels of a map after the checks every map passes (shape, count, scale, rotation, finite
/// and non-negative texels), with the scale applied.
fn checked_texels(
    source: Option<&Path>,
    width: usize,
    height: usize,
    mut texels: Vec<Rgb>,
    placement: Placement,
) -> Result<Vec<Rgb>> {
    let err = |what: String| match source {
        Some(p) => Error::file(p, what),
        None => Error::input(format!("environment map: {what}")),
    };
    let Placement { mapping, scale, rotate_deg } = placement;
    check_shape(source, width, height, mapping)?;
    if texels.len() != width * height {
        return Err(err(format!("{} texels given for a {width}×{height} map", texels.len())));
    }
    if !(scale.is_finite() && scale >= 0.0) {
        return Err(err(format!("environment scale must be finite and ≥ 0, got {scale}")));
    }
    if !rotate_deg.is_finite() {
        return Err(err(format!("environment rotation must be finite, got {rotate_deg}")));
    }
    let what = source.map_or("environment map".to_string(), |p| p.display().to_string());
    load::check_texels(&mut texels, width, false, &what)?;
    if scale != 1.0 {
        for t in &mut texels {
            *t *= scale;
        }
        if texels.iter().any(|t| !t.is_finite()) {
            return Err(err(format!("scale {scale} makes some texels overflow to infinity")));
        }
    }
    Ok(texels)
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
