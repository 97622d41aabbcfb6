//! Environment maps: loading, mappings, lookups and luminance importance sampling (SPEC section 3).
//!
//! An [`Environment`] is a radiance function on the sphere read from texels with a [`Filter`]:
//! the texel that a direction falls in (`nearest`, a piecewise-constant function) or the bilinear
//! interpolation of texel centres (`bilinear`, [`filter`]), times `scale`, after the direction
//! is rotated into the map frame by d_map = R_y(rotate_deg)·d (the right-handed rotation about
//! +Y, glam's `Mat3::from_rotation_y`). So a map loaded with rotation DEG shows in world
//! direction R_y(−DEG)·d what the unrotated map shows in d. The constructors read `nearest`
//! (what exact references integrate); the command line's default is `bilinear`.
//!
//! Importance sampling picks a texel from a [`Distribution2D`] whose weights are luminance × the
//! texel's solid angle (under `bilinear`, the mean of the interpolated luminance over the texel,
//! so that every lit direction can be drawn), then a point inside the texel. The statements
//! below about Y(L)/pdf are of `nearest`; under `bilinear` it varies within a texel as the
//! interpolation does, except where lat-long texels place their points by it:
//! - `latlong`: φ uniform across the texel and cos θ uniform between its row's edges, i.e. density
//!   ∝ |dω/d(u,v)| inside the texel. The solid-angle pdf is then constant over the texel,
//!   P(texel)/Ω(texel) with Ω = 2π/W·(cos θ₀ − cos θ₁) exact, so Y(L)/pdf equals the map's
//!   luminance integral Σ Y·Ω for every sample: finite at the poles, exact for a constant map.
//!   Under `bilinear` the point is instead placed in proportion to the interpolated luminance
//!   (in the same coordinates, [`filter::latlong_quadrants`]), so Y(L)/pdf stays the integral up
//!   to θ's curvature across one row; texels whose interpolation is flat to 25 % keep the
//!   uniform placement (Y(L)/pdf within 0.8–1.25× there), which saves its arithmetic on most of
//!   a smooth map. Without it, texels beside a sharp bright edge (a sun's disk) read up to 4×
//!   (beside it) or 16× (diagonally) more light near the edge than their weight says: on a
//!   diffuse sphere under a sun that made the error 7× that of `nearest` at 16 spp.
//! - `angular` and `cube`: uniform in uv inside the texel (for angular, inside the texel's part
//!   of the disk: rim texels are clipped analytically and sampled exactly uniformly there). The
//!   pdf is p(u,v)/|dω/d(u,v)|, so Y(L)/pdf = Σ · J(u,v)/J̄(texel): within a texel it varies by
//!   the spread of the Jacobian there (≈ 1 ± 1/S on the cube; up to a few × at the probe rim,
//!   where J → 0 and the pdf grows without bound while L/pdf → 0).
//!
//! The uniform environment ([`Environment::uniform`], SPEC's furnace default) is a 1×1 lat-long
//! map, so it is sampled uniformly over the sphere with pdf 1/4π by the same code.
//!
//! A map has two sampling distributions ([`Importance`]): the luminance one above, with full
//! support, for the `env` strategy; and for `mis` the **compensated** one of Karlík et al. 2019
//! (pbrt-v4's `compensatedDistribution`), weights max(0, Y − Ȳ)·Ω with Ȳ = ΣYΩ/ΣΩ the map's mean
//! luminance over the sphere. Under MIS the BRDF samples cover the directions it leaves out, so
//! light samples go where they beat the BRDF. A constant map has no compensated distribution: its
//! light samples would add nothing, and the BRDF strategy alone is the estimator (unbiased).

pub(crate) mod angular;
pub(crate) mod cube;
pub(crate) mod disk;
pub mod filter;
pub(crate) mod latlong;
pub mod load;
pub mod mapping;
pub(crate) mod texel;

pub use filter::Filter;
pub use mapping::Mapping;

use crate::error::{Error, Result};
use crate::sampling::bilinear::bilerp;
use crate::sampling::{CellDraw, Distribution2D};
use crate::{luminance, Rgb};
use glam::{Mat3, Vec2, Vec3};
use load::Image;
use mapping::Layout;
use texel::TexelPoint;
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

/// Which of a map's two sampling distributions a light sample is drawn from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Importance {
    /// Luminance × solid angle, Y·Ω per texel: every lit direction can be drawn (`env`).
    #[default]
    Luminance,
    /// max(0, Y − Ȳ)·Ω per texel, Ȳ the mean luminance over the sphere: for MIS only, whose BRDF
    /// samples cover what it leaves out (Karlík et al. 2019).
    Compensated,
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
    filter: Filter,
}

/// Scratch space of [`Environment::radiance_pdf_many`]: where each direction falls in the map.
#[derive(Default)]
pub struct Lookups {
    texels: Vec<u32>,
    /// Each direction's point in its texel and its map-frame cos θ.
    points: latlong::Points,
}

/// Scratch space of [`Environment::sample_many`]: the texels drawn, and where the samples'
/// directions fall for their look-ups.
#[derive(Default)]
pub struct Draws {
    cells: Vec<CellDraw>,
    /// The lat-long angles (φ, cos θ) of each sample's point in its texel.
    phi: Vec<f32>,
    cos_theta: Vec<f32>,
    dirs: Vec<Vec3>,
    points: latlong::Points,
}

impl Draws {
    /// Bytes per sample drawn.
    pub const BYTES_PER_ITEM: usize = std::mem::size_of::<CellDraw>()
        + 2 * std::mem::size_of::<f32>()
        + std::mem::size_of::<Vec3>()
        + latlong::Points::BYTES_PER_ITEM;
}

impl Lookups {
    /// Bytes per direction looked up.
    pub const BYTES_PER_ITEM: usize = std::mem::size_of::<u32>() + latlong::Points::BYTES_PER_ITEM;
}

/// An environment map with its mapping, scale, rotation and (when lit) sampling distribution.
#[derive(Clone, Debug)]
pub struct Environment {
    width: usize,
    height: usize,
    mapping: Mapping,
    /// How radiance is read from the texels; the distributions' weights follow it.
    filter: Filter,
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
    /// max(0, Y − Ȳ) × solid angle per texel; `None` when no texel is above the mean.
    compensated: Option<Distribution2D>,
    /// latlong: the compensated distribution's pdf per texel (row-major; empty without one).
    compensated_pdf: Vec<f32>,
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

    /// How radiance is read from the texels.
    pub fn filter(&self) -> Filter {
        self.filter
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
    fn texel_luminances(&self) -> Vec<f64> {
        let own: Vec<f64> = self.texels.iter().map(|t| luminance(t.radiance) as f64).collect();
        filter::texel_luminances(self.filter, &self.layout, self.width, self.height, &own)
    }

    /// The radiance at map-frame point `p` as the map's filter reads it.
    #[inline]
    fn radiance_at(&self, p: TexelPoint) -> Rgb {
        filter::radiance(self.filter, &self.layout, self.width, p, |i| self.texels[i].radiance)
    }

    /// The radiance from map-frame direction `d` as the map's filter reads it.
    #[inline]
    fn radiance_in_map_frame(&self, d: Vec3) -> Rgb {
        match (self.filter, &self.layout) {
            (Filter::Nearest, _) => {
                let (x, y) = self.mapping.texel(d, self.width, self.height);
                self.texels[y * self.width + x].radiance
            }
            (Filter::Bilinear, Layout::LatLong(rows)) => {
                self.bilinear_latlong(rows, latlong::texel_point(d, self.width, self.height))
            }
            (Filter::Bilinear, _) => self.radiance_at(self.mapping.texel_point(d, self.width, self.height)),
        }
    }

    /// [`filter::bilinear`] of a lat-long map at `p`, where no neighbour is ever missing
    /// (columns wrap, rows clamp): the same taps summed in the same order, so the same bits,
    /// without the mapping's dispatch or the renormalisation's bookkeeping in the loop.
    #[inline]
    fn bilinear_latlong(&self, rows: &latlong::LatLong, p: TexelPoint) -> Rgb {
        let [own, rest @ ..] = filter::taps(p);
        let mut sum = self.texels[p.y * self.width + p.x].radiance * own.2;
        for (dx, dy, w) in rest {
            // As in `filter::bilinear`: a zero weight reads no neighbour.
            if w != 0.0 {
                let (x, y) = rows.neighbour(p.x, p.y, dx, dy);
                sum += self.texels[y * self.width + x].radiance * w;
            }
        }
        sum
    }

    /// Whether a texel's bilinear luminance is so nearly constant (its nodes within 25 % of each
    /// other) that placing its light samples uniformly loses less than the placement's
    /// arithmetic costs: luminance/pdf then stays within 0.8–1.25× of the map's integral there.
    fn flat(q: &crate::sampling::bilinear::Quadrants) -> bool {
        let nodes = q.n.iter().flatten();
        let (lo, hi) = nodes.fold((f32::INFINITY, 0.0f32), |(lo, hi), &v| (lo.min(v), hi.max(v)));
        hi <= 1.25 * lo
    }

    /// The pdf at a point with placement density `q` in a texel whose stored pdf is `stored`
    /// (of either importance): a placed texel's (stored < 0) is −stored·q, a flat one's stored.
    #[inline]
    fn placed_pdf(stored: f32, q: f32) -> f32 {
        if stored < 0.0 {
            -stored * q
        } else {
            stored
        }
    }

    /// Whether light samples are placed inside their texel in proportion to the bilinear
    /// luminance ([`filter::latlong_quadrants`]) rather than uniformly: lat-long maps under
    /// `bilinear`, but not the uniform sky, on which both are the same.
    #[inline]
    fn places_bilinear(&self) -> bool {
        self.filter == Filter::Bilinear && matches!(self.layout, Layout::LatLong(_)) && self.constant().is_none()
    }

    /// [`Environment::bilinear_latlong`] at `p` with q, the placement's unnormalised density
    /// there (the bilinear luminance's quarter through the four taps' nodes, at in-texel y from
    /// `cos_theta`): the radiance is the same bits, and the pdf is
    /// [`Environment::placed_pdf`] of the texel's stored pdf and q.
    #[inline]
    fn bilinear_latlong_q(&self, rows: &latlong::LatLong, p: TexelPoint, cos_theta: f32) -> (Rgb, f32) {
        let [own, rest @ ..] = filter::taps(p);
        let texel = self.texels[p.y * self.width + p.x].radiance;
        let mut sum = texel * own.2;
        let mut l = [0.0f32; 3];
        for (k, (dx, dy, w)) in rest.into_iter().enumerate() {
            let (x, y) = rows.neighbour(p.x, p.y, dx, dy);
            let r = self.texels[y * self.width + x].radiance;
            if w != 0.0 {
                sum += r * w;
            }
            l[k] = luminance(r);
        }
        let c = luminance(texel);
        let tx = (2.0 * p.fx - 1.0).abs().min(1.0);
        let (m, sy) = (rows.row_mid(p.y), rows.in_texel_y(p.y, cos_theta));
        // The quarter is the taps' (by fy); t runs from the centre line to the texel's edge.
        let ty = if p.fy < 0.5 { (m - sy) / m } else { (sy - m) / (1.0 - m) }.clamp(0.0, 1.0);
        let q = bilerp(c, 0.5 * (c + l[0]), 0.5 * (c + l[1]), 0.25 * (c + l[0] + l[1] + l[2]), tx, ty);
        (sum, q)
    }

    /// (radiance, pdf of `importance`) at map-frame direction `d` of a map that
    /// [`Environment::places_bilinear`]: the one look-up both a light sample and
    /// `radiance_pdf_of` use, so that they agree bit for bit.
    #[inline]
    fn bilinear_latlong_radiance_pdf(&self, importance: Importance, rows: &latlong::LatLong, d: Vec3) -> (Rgb, f32) {
        let p = latlong::texel_point(d, self.width, self.height);
        let (radiance, q) = self.bilinear_latlong_q(rows, p, d.y);
        (radiance, Self::placed_pdf(self.texel_pdf(importance, p.y * self.width + p.x), q))
    }

    /// Loads, and throws away, the lines a bilinear look-up at each of `points` will read: its
    /// texel, the other row's tap and (under `importance`) the stored pdf. Why: escaped rays go
    /// anywhere on a map that does not fit in L2, and in the look-up loop each load waits behind
    /// the previous look-up's arithmetic, so few misses are in flight; in this loop nothing else
    /// is, and the look-ups then find their lines in cache. It changes no value. The escapes of
    /// BRDF samples on a frame-filling sphere under the 1024×512 courtyard map took 25 % less time
    /// (three alternating runs; whole renders of the peers' sphere_env 2 %, sphere_plane_env 3 %);
    /// a pass like it before the light samples' placement gained nothing measurable.
    #[inline]
    fn touch(&self, points: &latlong::Points, importance: Option<Importance>) {
        let (w, last_row) = (self.width, self.height - 1);
        let mut bits = 0u32;
        for i in 0..points.len() {
            let (x, y) = (points.x[i] as usize, points.y[i] as usize);
            let other = if points.fy[i] < 0.5 { y.saturating_sub(1) } else { (y + 1).min(last_row) };
            bits |= self.texels[y * w + x].pdf.to_bits() | self.texels[other * w + x].pdf.to_bits();
            if let Some(importance) = importance {
                bits |= self.texel_pdf(importance, y * w + x).to_bits();
            }
        }
        std::hint::black_box(bits);
    }

    /// The in-texel point of uniforms `s` in texel (x, y): placed by the bilinear luminance when
    /// the map [`Environment::places_bilinear`] and the texel is not flat, else `s` itself
    /// (uniform).
    #[inline]
    fn place_in_texel(&self, rows: &latlong::LatLong, x: usize, y: usize, s: Vec2) -> Vec2 {
        if !(self.places_bilinear() && self.texels[y * self.width + x].pdf < 0.0) {
            return s;
        }
        filter::latlong_quadrants(rows, self.width, x, y, |i| own_lum(&self.texels, i)).sample(s)
    }

    /// The mean luminance over the sphere, Ȳ = Σ Y·Ω / Σ Ω over the texels' valid parts.
    fn mean_luminance(&self, lum: &[f64]) -> f64 {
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

    /// The distribution of `importance`, if the map has it.
    #[inline]
    fn distribution(&self, importance: Importance) -> Option<&Distribution2D> {
        match importance {
            Importance::Luminance => self.dist.as_ref(),
            Importance::Compensated => self.compensated.as_ref(),
        }
    }

    /// The latlong pdf of `importance` of texel `i` (stored per texel).
    #[inline]
    fn texel_pdf(&self, importance: Importance, i: usize) -> f32 {
        match importance {
            Importance::Luminance => self.texels[i].pdf,
            Importance::Compensated => self.compensated_pdf.get(i).copied().unwrap_or(0.0),
        }
    }

    /// Radiance from world direction `dir`: at d_map = R_y(rotate)·dir, the texel it falls in
    /// (`nearest`) or the bilinear interpolation of texel centres (`bilinear`), times scale.
    pub fn radiance(&self, dir: Vec3) -> Rgb {
        if let Some(t) = self.constant() {
            return t.radiance;
        }
        self.radiance_in_map_frame(self.to_map * dir)
    }

    /// Draws a direction with density [`Environment::pdf`] from two uniforms in [0,1)²;
    /// `None` if the map has no distribution or the sample has weight zero (measure-zero edges).
    pub fn sample(&self, u: Vec2) -> Option<EnvSample> {
        self.sample_from(Importance::Luminance, u)
    }

    /// Draws a direction from the distribution of `importance`, with density
    /// [`Environment::pdf_of`]; `None` as for [`Environment::sample`].
    pub fn sample_from(&self, importance: Importance, u: Vec2) -> Option<EnvSample> {
        let dist = self.distribution(importance)?;
        let ((x, y), _, s) = dist.sample_discrete(u);
        self.sample_in_texel(importance, x, y, s)
    }

    /// [`Environment::sample_from`] of every `u` (`out[i]` for `u[i]`), the same samples drawn
    /// stage by stage over all of them (rows, then columns, then points in the texels, then
    /// their radiances), so that the table look-ups of many samples are in flight together;
    /// `draws` is scratch space. With `normals` (one per sample), a sample whose direction d has
    /// d·n ≤ 0, below the surface it was drawn for, comes out as None without its radiance and
    /// pdf look-up: under a map's own distribution about half the samples of a surface point.
    pub fn sample_many(
        &self,
        importance: Importance,
        u: &[Vec2],
        normals: Option<&[Vec3]>,
        draws: &mut Draws,
        out: &mut Vec<Option<EnvSample>>,
    ) {
        out.clear();
        let Draws { cells, phi, cos_theta, dirs, points } = draws;
        let Some(dist) = self.distribution(importance) else {
            out.resize(u.len(), None);
            return;
        };
        // `<=` rather than `>`, so that a NaN normal culls nothing (the caller's test decides).
        let below = |i: usize, d: Vec3| normals.is_some_and(|n| d.dot(n[i]) <= 0.0);
        dist.sample_discrete_many(u, cells);
        let Layout::LatLong(rows) = &self.layout else {
            out.extend(cells.iter().enumerate().map(|(i, c)| {
                self.sample_in_texel(importance, c.x as usize, c.y as usize, c.s).filter(|s| !below(i, s.dir))
            }));
            return;
        };
        // Lat-long points well inside their texel (the fast path of `sample_in_texel`): their
        // angles, then (over arrays) their directions, then under `nearest` the pdf from the
        // probability the draw found (bit for bit the texel's stored pdf, without reading it);
        // their radiances (and under `bilinear`, pdfs) are gathered in a pass of their own.
        // Other points (φ = NaN here) take `sample_placed`'s careful path; done, x = MAX.
        // A texel wholly below its sample's normal is culled before its placement (x = MAX).
        phi.clear();
        cos_theta.clear();
        for (i, c) in cells.iter_mut().enumerate() {
            let (x, y) = (c.x as usize, c.y as usize);
            if normals.is_some_and(|n| rows.texel_below(x, y, self.to_map * n[i])) {
                c.x = u32::MAX;
                phi.push(0.0);
                cos_theta.push(1.0);
                continue;
            }
            let s = self.place_in_texel(rows, x, y, c.s);
            let (a, ct) = if Self::well_inside(rows, y, s) {
                rows.angles_in_texel_f32(x, y, s)
            } else {
                c.s = s;
                (f32::NAN, 1.0)
            };
            phi.push(a);
            cos_theta.push(ct);
        }
        latlong::directions_f32(phi, cos_theta, self.to_world, dirs);
        let mut pending = false;
        for (i, ((c, &dir), a)) in cells.iter_mut().zip(dirs.iter()).zip(phi.iter()).enumerate() {
            let (x, y) = (c.x as usize, c.y as usize);
            if c.x == u32::MAX {
                out.push(None);
                continue;
            }
            if a.is_nan() {
                out.push(self.sample_placed(importance, x, y, c.s).filter(|s| !below(i, s.dir)));
                c.x = u32::MAX;
                continue;
            }
            if below(i, dir) {
                out.push(None);
                c.x = u32::MAX;
                continue;
            }
            let pdf = rows.pdf(c.p, y) as f32;
            out.push((pdf > 0.0 && pdf.is_finite()).then_some(EnvSample { dir, radiance: Rgb::ZERO, pdf }));
            pending = true;
        }
        if !pending {
            return;
        }
        if self.filter == Filter::Nearest {
            for (c, o) in cells.iter().zip(out.iter_mut()) {
                if let (Some(s), true) = (o.as_mut(), c.x != u32::MAX) {
                    s.radiance = self.texels[c.y as usize * self.width + c.x as usize].radiance;
                }
            }
            return;
        }
        // Bilinear: the look-up `radiance_pdf_of(dir)` makes, so that the two agree bit for bit.
        // Where each pending direction falls first (arithmetic over arrays), then the texels.
        dirs.clear();
        dirs.extend(
            cells.iter().zip(out.iter()).filter_map(|(c, o)| o.as_ref().filter(|_| c.x != u32::MAX)).map(|s| s.dir),
        );
        latlong::texel_points(dirs, self.to_map, self.width, self.height, points);
        let (mut k, places) = (0, self.places_bilinear());
        for (c, o) in cells.iter().zip(out.iter_mut()) {
            if let (Some(s), true) = (o.as_mut(), c.x != u32::MAX) {
                let (p, cos_theta) = (points.get(k), points.cos_theta[k]);
                k += 1;
                if !places {
                    s.radiance = self.bilinear_latlong(rows, p);
                    continue;
                }
                let (radiance, q) = self.bilinear_latlong_q(rows, p, cos_theta);
                let pdf = Self::placed_pdf(self.texel_pdf(importance, p.y * self.width + p.x), q);
                if pdf > 0.0 && pdf.is_finite() {
                    (s.radiance, s.pdf) = (radiance, pdf);
                } else {
                    *o = None;
                }
            }
        }
    }

    /// Whether in-texel coordinates `s` in row `y` are far enough from the texel's edges that
    /// the rounded direction cannot land in a neighbour: then the texel's look-up needs no check.
    /// The margin covers f32 rounding of the direction (and of [`latlong::atan2_f32`]): the
    /// row's cos θ span must dwarf one ulp.
    #[inline]
    fn well_inside(rows: &latlong::LatLong, y: usize, s: Vec2) -> bool {
        const MARGIN: f32 = 0.02;
        let inside = |t: f32| (MARGIN..=1.0 - MARGIN).contains(&t);
        inside(s.x) && inside(s.y) && rows.row_span(y) >= 1e-4
    }

    /// (`radiance(d)`, `pdf_of(importance, d)`) of every direction in `dirs` into `out`, or
    /// (`radiance(d)`, 0) when `importance` is None (no pdf wanted, none computed): the texels of
    /// all first (straight-line arithmetic), then their values (independent loads, many cache
    /// misses in flight at once); `scratch` is scratch space.
    pub fn radiance_pdf_many(
        &self,
        importance: Option<Importance>,
        dirs: &[Vec3],
        scratch: &mut Lookups,
        out: &mut Vec<(Rgb, f32)>,
    ) {
        out.clear();
        let rows = match &self.layout {
            Layout::LatLong(rows) if self.constant().is_none() && self.texels.len() <= u32::MAX as usize => rows,
            _ => {
                out.extend(dirs.iter().map(|&d| match importance {
                    Some(importance) => self.radiance_pdf_of(importance, d),
                    None => (self.radiance(d), 0.0),
                }));
                return;
            }
        };
        let sampled = importance.filter(|&i| self.distribution(i).is_some());
        if self.filter == Filter::Bilinear {
            let points = &mut scratch.points;
            latlong::texel_points(dirs, self.to_map, self.width, self.height, points);
            self.touch(points, sampled);
            out.extend((0..points.len()).map(|i| {
                let p = points.get(i);
                let Some(importance) = sampled else {
                    return (self.bilinear_latlong(rows, p), 0.0);
                };
                let (radiance, q) = self.bilinear_latlong_q(rows, p, points.cos_theta[i]);
                (radiance, Self::placed_pdf(self.texel_pdf(importance, p.y * self.width + p.x), q))
            }));
            return;
        }
        let texels = &mut scratch.texels;
        texels.clear();
        texels.extend(dirs.iter().map(|&d| {
            let (x, y) = latlong::texel(self.to_map * d, self.width, self.height);
            (y * self.width + x) as u32
        }));
        out.extend(texels.iter().map(|&i| {
            let i = i as usize;
            (self.texels[i].radiance, sampled.map_or(0.0, |importance| self.texel_pdf(importance, i)))
        }));
    }

    /// The direction from uniforms `s` inside texel (x, y), chosen from the distribution of
    /// `importance`, with its radiance and pdf.
    #[inline]
    fn sample_in_texel(&self, importance: Importance, x: usize, y: usize, s: Vec2) -> Option<EnvSample> {
        match &self.layout {
            Layout::LatLong(rows) => self.sample_placed(importance, x, y, self.place_in_texel(rows, x, y, s)),
            _ => self.sample_placed(importance, x, y, s),
        }
    }

    /// The direction at in-texel coordinates `s` of texel (x, y) (already placed: see
    /// [`Environment::place_in_texel`]), chosen from the distribution of `importance`, with its
    /// radiance and pdf.
    #[inline]
    fn sample_placed(&self, importance: Importance, x: usize, y: usize, s: Vec2) -> Option<EnvSample> {
        // Fast path (lat-long): a point well inside its texel cannot round into a neighbour, so
        // the look-up below would only confirm (x, y); its pdf depends on the texel alone (but
        // in a placed texel, where it comes from the bilinear look-up of the direction). The
        // margin covers f32 rounding of the direction: the row's cos θ span must dwarf one ulp.
        if let Layout::LatLong(rows) = &self.layout {
            if Self::well_inside(rows, y, s) {
                // The texel first: its cache miss then overlaps with the direction's trigonometry.
                let i = y * self.width + x;
                let (radiance, pdf) = (self.texels[i].radiance, self.texel_pdf(importance, i));
                let dir = (self.to_world * rows.point_in_texel_f32(x, y, s)).normalize();
                let (radiance, pdf) = match self.filter {
                    Filter::Nearest => (radiance, pdf),
                    _ if self.places_bilinear() => {
                        self.bilinear_latlong_radiance_pdf(importance, rows, self.to_map * dir)
                    }
                    Filter::Bilinear => (self.radiance_in_map_frame(self.to_map * dir), pdf),
                };
                return (pdf > 0.0 && pdf.is_finite()).then_some(EnvSample { dir, radiance, pdf });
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
        let (radiance, pdf) = match &self.layout {
            Layout::LatLong(rows) if self.places_bilinear() => {
                self.bilinear_latlong_radiance_pdf(importance, rows, d_map)
            }
            _ => (self.radiance_in_map_frame(d_map), self.pdf_in_map_frame(importance, d_map, tx, ty)),
        };
        if !(pdf > 0.0 && pdf.is_finite()) {
            return None;
        }
        Some(EnvSample { dir, radiance, pdf })
    }

    /// Density of [`Environment::sample`] per unit solid angle at world direction `dir`:
    /// p(u,v)/|dω/d(u,v)| (latlong: P(texel)/Ω(texel)); 0 without a distribution.
    pub fn pdf(&self, dir: Vec3) -> f32 {
        self.pdf_of(Importance::Luminance, dir)
    }

    /// Density of [`Environment::sample_from`] with `importance` at world direction `dir`.
    pub fn pdf_of(&self, importance: Importance, dir: Vec3) -> f32 {
        if self.distribution(importance).is_none() {
            return 0.0;
        }
        self.radiance_pdf_of(importance, dir).1
    }

    /// (`radiance(dir)`, `pdf(dir)`) from one texel lookup: what an escaping BRDF-sampled ray
    /// needs for its MIS weight.
    #[inline]
    pub fn radiance_pdf(&self, dir: Vec3) -> (Rgb, f32) {
        self.radiance_pdf_of(Importance::Luminance, dir)
    }

    /// (`radiance(dir)`, `pdf_of(importance, dir)`) from one texel lookup.
    #[inline]
    pub fn radiance_pdf_of(&self, importance: Importance, dir: Vec3) -> (Rgb, f32) {
        let sampled = self.distribution(importance).is_some();
        if let Some(t) = self.constant() {
            return (t.radiance, if sampled { self.texel_pdf(importance, 0) } else { 0.0 });
        }
        let d = self.to_map * dir;
        if let (Layout::LatLong(rows), true) = (&self.layout, sampled && self.places_bilinear()) {
            return self.bilinear_latlong_radiance_pdf(importance, rows, d);
        }
        let (x, y, radiance) = match self.filter {
            Filter::Nearest => {
                let (x, y) = self.mapping.texel(d, self.width, self.height);
                (x, y, self.texels[y * self.width + x].radiance)
            }
            Filter::Bilinear => {
                let p = self.mapping.texel_point(d, self.width, self.height);
                (p.x, p.y, self.radiance_at(p))
            }
        };
        let i = y * self.width + x;
        if !sampled {
            (radiance, 0.0)
        } else if self.mapping == Mapping::LatLong {
            (radiance, self.texel_pdf(importance, i))
        } else {
            (radiance, self.pdf_in_map_frame(importance, d, x, y))
        }
    }

    /// The one texel of a 1×1 lat-long map (the uniform sky), whose radiance and pdf are the
    /// same in every direction, so a look-up needs no trigonometry.
    #[inline]
    fn constant(&self) -> Option<Texel> {
        (self.texels.len() == 1 && self.mapping == Mapping::LatLong).then(|| self.texels[0])
    }

    /// The pdf of `importance` at map-frame direction `d`, which lies in texel (x, y).
    fn pdf_in_map_frame(&self, importance: Importance, d: Vec3, x: usize, y: usize) -> f32 {
        let Some(dist) = self.distribution(importance) else {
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

    /// Whether the map has the distribution of `importance` (the compensated one needs a texel
    /// above the mean luminance: a constant map has none).
    pub fn has(&self, importance: Importance) -> bool {
        self.distribution(importance).is_some()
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

    /// Σ Y(texel)·Ω(texel) with scale applied (0 when black), Y as the distributions weigh it:
    /// under `nearest` ∫ Y(L) dω exactly, and every latlong sample has Y(radiance)/pdf equal to
    /// it; under `bilinear` ∫ Y(L) dω up to the Jacobian's variation within each texel.
    pub fn luminance_integral(&self) -> f64 {
        self.luminance_integral
    }

    /// Bytes held: texels (16 each: radiance and pdf), the compensated pdfs (4 each), plus each
    /// distribution's f64 CDFs ((W+1)·H + H + 1 entries).
    pub fn memory_bytes(&self) -> usize {
        let texels = self.texels.len() * std::mem::size_of::<Texel>() + self.compensated_pdf.len() * 4;
        let one =
            ((self.width + 1) * self.height + self.height + 1) * 8 + self.height * 4 * std::mem::size_of::<usize>();
        let dist = one * (self.dist.is_some() as usize + self.compensated.is_some() as usize);
        std::mem::size_of::<Self>() + texels + self.layout.memory_bytes() + dist
    }
}

/// The luminance of texel `i`, as the placement's nodes read it.
#[inline]
fn own_lum(texels: &[Texel], i: usize) -> f32 {
    luminance(texels[i].radiance)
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

#[cfg(test)]
mod tests;
