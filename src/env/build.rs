//! Building an [`Environment`]: its constructors, the checks every map passes (shape, texel
//! count, scale, rotation, texel values), and its sampling distributions' weights (luminance ×
//! solid angle, and the compensated max(0, Y − Ȳ) × solid angle).

use std::f64::consts::PI;
use std::path::Path;

use glam::{Mat3, Vec3};

use super::load::{self, Image};
use super::mapping::Layout;
use super::{filter, own_lum, Environment, Filter, Importance, Mapping, Texel};
use crate::error::{Error, Result};
use crate::sampling::Distribution2D;
use crate::{luminance, Rgb};

/// Where a map sits on the sphere: its mapping, radiance scale and rotation about +Y.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Placement {
    mapping: Mapping,
    scale: f32,
    rotate_deg: f32,
    filter: Filter,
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
            filter: Filter::Nearest,
            layout: Layout::new(Mapping::LatLong, 1, 1),
            texels: vec![Texel { radiance: texel, pdf: 0.0 }],
            to_map: Mat3::IDENTITY,
            to_world: Mat3::IDENTITY,
            dist: None,
            compensated: None,
            compensated_pdf: Vec::new(),
            luminance_integral: 0.0,
        };
        let w = luminance(texel) as f64 * 4.0 * PI;
        if w > 0.0 {
            // A single positive weight cannot be rejected; if it were, the map is merely unsampled.
            env.dist = Distribution2D::new(&[w as f32], 1, 1).ok();
            env.luminance_integral = w;
            env.texels[0].pdf = env.pdf_in_map_frame(Importance::Luminance, Vec3::Y, 0, 0);
        }
        env
    }

    /// Reads `path` (`.hdr` or `.exr`) as a map with `mapping`, `scale` and `rotate_deg`, read
    /// with [`Filter::Nearest`] (see [`Environment::load_filtered`]).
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
        Self::load_filtered(path, mapping, scale, rotate_deg, sanitize, Filter::Nearest)
    }

    /// [`Environment::load`] with its radiance read with `filter`.
    pub fn load_filtered(
        path: &Path,
        mapping: Mapping,
        scale: f32,
        rotate_deg: f32,
        sanitize: bool,
        filter: Filter,
    ) -> Result<(Environment, usize)> {
        let mut img = load::read_image(path)?;
        check_shape(Some(path), img.width, img.height, mapping)?;
        let what = path.display().to_string();
        let zeroed = load::check_texels(&mut img.texels, img.width, sanitize, &what)?;
        let env = Self::build(Some(path), img, Placement { mapping, scale, rotate_deg, filter })?;
        Ok((env, zeroed))
    }

    /// A map from row-major `texels` (`width·height`, row 0 at the top), read with
    /// [`Filter::Nearest`] (see [`Environment::with_filter`]); errors as for `load` (a bad texel
    /// is always an error here: sanitize before calling).
    pub fn from_texels(
        width: usize,
        height: usize,
        texels: Vec<Rgb>,
        mapping: Mapping,
        scale: f32,
        rotate_deg: f32,
    ) -> Result<Self> {
        let placement = Placement { mapping, scale, rotate_deg, filter: Filter::Nearest };
        Self::build(None, Image { width, height, texels }, placement)
    }

    /// The map read with `filter`, its sampling distributions rebuilt for it.
    pub fn with_filter(mut self, filter: Filter) -> Result<Self> {
        if filter != self.filter {
            self.filter = filter;
            // A 1×1 map reads its one texel either way: its distribution stays as it is.
            if self.constant().is_none() {
                self.build_distributions()?;
            }
        }
        Ok(self)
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
            filter: placement.filter,
            layout: Layout::new(placement.mapping, width, height),
            texels: texels.iter().map(|&radiance| Texel { radiance, pdf: 0.0 }).collect(),
            to_map,
            to_world: to_map.transpose(),
            dist: None,
            compensated: None,
            compensated_pdf: Vec::new(),
            luminance_integral: 0.0,
        };
        env.build_distributions()?;
        Ok(env)
    }

    /// The sampling distributions (and latlong per-texel pdfs) of the texels as read with the
    /// map's filter; none when the map is black.
    fn build_distributions(&mut self) -> Result<()> {
        let (width, height) = (self.width, self.height);
        self.dist = None;
        self.compensated = None;
        self.compensated_pdf = Vec::new();
        self.luminance_integral = 0.0;
        for t in &mut self.texels {
            t.pdf = 0.0;
        }
        let env = self;
        let lum = env.texel_luminances();
        let (weights, total) = env.sampling_weights(&lum, 0.0);
        if total > 0.0 && total.is_finite() {
            let dist = |w: &[f32]| {
                Distribution2D::new(w, width, height)
                    .map_err(|e| Error::internal(format!("environment sampling distribution: {e}")))
            };
            env.dist = Some(dist(&weights)?);
            env.luminance_integral = total;
            let (weights, rest) = env.sampling_weights(&lum, env.mean_luminance(&lum));
            if rest > 0.0 {
                env.compensated = Some(dist(&weights)?);
            }
            if env.mapping == Mapping::LatLong {
                if env.compensated.is_some() {
                    env.compensated_pdf = vec![0.0; width * height];
                }
                // A texel whose light samples are placed in proportion to q has pdf P/Ω · q/q̄:
                // it stores −P/(Ω q̄), and a look-up multiplies by its q (see `placed_pdf`).
                let placed = env.places_bilinear();
                for y in 0..height {
                    for x in 0..width {
                        let i = y * width + x;
                        let per = match &env.layout {
                            Layout::LatLong(rows) if placed && lum[i] > 0.0 => {
                                let q = filter::latlong_quadrants(rows, width, x, y, |j| own_lum(&env.texels, j));
                                if Self::flat(&q) {
                                    1.0
                                } else {
                                    -1.0 / lum[i] as f32
                                }
                            }
                            _ => 1.0,
                        };
                        env.texels[i].pdf = env.pdf_in_map_frame(Importance::Luminance, Vec3::Y, x, y) * per;
                        if i < env.compensated_pdf.len() {
                            env.compensated_pdf[i] = env.pdf_in_map_frame(Importance::Compensated, Vec3::Y, x, y) * per;
                        }
                    }
                }
            }
        }
        Ok(())
    }

    /// Each texel's luminance as the sampling distributions weigh it (row-major): Y of its
    /// radiance, or under `bilinear` the mean over the texel of the interpolated luminance
    /// (so that every direction with radiance > 0 can be sampled: see [`filter`]).
    pub(super) fn texel_luminances(&self) -> Vec<f64> {
        let own: Vec<f64> = self.texels.iter().map(|t| luminance(t.radiance) as f64).collect();
        filter::texel_luminances(self.filter, &self.layout, self.width, self.height, &own)
    }

    /// Whether a texel's bilinear luminance is so nearly constant (its nodes within 25 % of each
    /// other) that placing its light samples uniformly loses less than the placement's
    /// arithmetic costs: luminance/pdf then stays within 0.8–1.25× of the map's integral there.
    fn flat(q: &crate::sampling::bilinear::Quadrants) -> bool {
        let nodes = q.n.iter().flatten();
        let (lo, hi) = nodes.fold((f32::INFINITY, 0.0f32), |(lo, hi), &v| (lo.min(v), hi.max(v)));
        hi <= 1.25 * lo
    }

    /// The mean luminance over the sphere, Ȳ = Σ Y·Ω / Σ Ω over the texels' valid parts.
    pub(super) fn mean_luminance(&self, lum: &[f64]) -> f64 {
        let (mut sum, mut area) = (0.0f64, 0.0f64);
        for y in 0..self.height {
            for x in 0..self.width {
                let omega = self.layout.texel_solid_angle(x, y);
                sum += lum[y * self.width + x] * omega;
                area += omega;
            }
        }
        if area > 0.0 {
            sum / area
        } else {
            0.0
        }
    }

    /// Each texel's weight, max(0, Y − `offset`) × the solid angle of its valid part
    /// (row-major), and their sum as the f32 weights add up. Offsets within rounding of Y
    /// (10⁻⁶ of it) count as equal, so that a constant map compensates to nothing rather than
    /// to rounding noise.
    fn sampling_weights(&self, lum: &[f64], offset: f64) -> (Vec<f32>, f64) {
        let mut weights = vec![0f32; self.width * self.height];
        let mut total = 0.0f64;
        for y in 0..self.height {
            for x in 0..self.width {
                let i = y * self.width + x;
                let above = lum[i] - offset;
                if lum[i] <= 0.0 || above <= 1e-6 * offset {
                    continue;
                }
                weights[i] = (above * self.layout.texel_solid_angle(x, y)) as f32;
                total += weights[i] as f64;
            }
        }
        (weights, total)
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
    let Placement { mapping, scale, rotate_deg, .. } = placement;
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
