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
//!
//! An environment is built and checked in `build.rs`, looked up in `lookup.rs` and sampled in
//! `sample.rs`; the texels and distributions those three share are declared here.

pub(crate) mod angular;
mod build;
pub(crate) mod cube;
pub(crate) mod disk;
pub mod filter;
pub mod irradiance;
pub(crate) mod latlong;
pub mod load;
mod lookup;
pub mod mapping;
mod sample;
pub(crate) mod texel;

pub use filter::Filter;
pub use irradiance::Irradiance;
pub use lookup::Lookups;
pub use mapping::Mapping;
pub use sample::{Draws, EnvSample};

use crate::sampling::Distribution2D;
use crate::{luminance, Rgb};
use glam::Mat3;
use mapping::Layout;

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
    /// How radiance is read from the texels.
    pub fn filter(&self) -> Filter {
        self.filter
    }

    /// Whether light samples are placed inside their texel in proportion to the bilinear
    /// luminance ([`filter::latlong_quadrants`]) rather than uniformly: lat-long maps under
    /// `bilinear`, but not the uniform sky, on which both are the same.
    #[inline]
    fn places_bilinear(&self) -> bool {
        self.filter == Filter::Bilinear && matches!(self.layout, Layout::LatLong(_)) && self.constant().is_none()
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

    /// The one texel of a 1×1 lat-long map (the uniform sky), whose radiance and pdf are the
    /// same in every direction, so a look-up needs no trigonometry.
    #[inline]
    fn constant(&self) -> Option<Texel> {
        (self.texels.len() == 1 && self.mapping == Mapping::LatLong).then(|| self.texels[0])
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

#[cfg(test)]
mod tests;
