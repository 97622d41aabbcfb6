//! The lights a glTF file places with `KHR_lights_punctual` (SPEC section 4, Lights): points,
//! spots and directional lights in world space, in the map's radiometric units.

use glam::Vec3;

use crate::Rgb;

/// What a punctual light is, in world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Punctual {
    /// A point at `position` of radiant intensity `intensity` (W/sr) in every direction.
    Point {
        /// Where it is.
        position: Vec3,
        /// Radiant intensity I = color × intensity (× `--light-scale`), W/sr.
        intensity: Rgb,
    },
    /// A point that shines along `direction` with glTF's cone falloff: I·t², where
    /// t = clamp((cos θ − cos_outer)/(cos_inner − cos_outer), 0, 1) (a hard edge when equal).
    Spot {
        /// Where it is.
        position: Vec3,
        /// Unit direction it shines along (the node's −Z).
        direction: Vec3,
        /// Radiant intensity on the axis, W/sr.
        intensity: Rgb,
        /// cos of `innerConeAngle`.
        cos_inner: f32,
        /// cos of `outerConeAngle` (≤ `cos_inner`).
        cos_outer: f32,
    },
    /// Light from infinitely far away travelling along `direction`.
    Directional {
        /// Unit direction the light travels (the node's −Z); it arrives from −`direction`.
        direction: Vec3,
        /// Irradiance E on a surface facing it, W/m².
        irradiance: Rgb,
    },
}

/// One `KHR_lights_punctual` light as a node places it.
#[derive(Clone, Debug, PartialEq)]
pub struct PunctualLight {
    /// The light's name in the file (or "light N").
    pub name: String,
    /// Its kind, position, direction and strength.
    pub light: Punctual,
}

impl Punctual {
    /// This light with its intensity (or irradiance) multiplied by `s` (`--light-scale`).
    pub fn scaled(self, s: f32) -> Self {
        match self {
            Punctual::Point { position, intensity } => Punctual::Point { position, intensity: intensity * s },
            Punctual::Spot { position, direction, intensity, cos_inner, cos_outer } => {
                Punctual::Spot { position, direction, intensity: intensity * s, cos_inner, cos_outer }
            }
            Punctual::Directional { direction, irradiance } => {
                Punctual::Directional { direction, irradiance: irradiance * s }
            }
        }
    }

    /// "point", "spot" or "directional".
    pub fn kind(&self) -> &'static str {
        match self {
            Punctual::Point { .. } => "point",
            Punctual::Spot { .. } => "spot",
            Punctual::Directional { .. } => "directional",
        }
    }

    /// Its strength: the radiant intensity (W/sr) of a point or spot (on the axis), the
    /// irradiance (W/m²) of a directional light.
    pub fn strength(&self) -> Rgb {
        match *self {
            Punctual::Point { intensity, .. } | Punctual::Spot { intensity, .. } => intensity,
            Punctual::Directional { irradiance, .. } => irradiance,
        }
    }

    /// Where it is (None for a directional light, which is infinitely far away).
    pub fn position(&self) -> Option<Vec3> {
        match *self {
            Punctual::Point { position, .. } | Punctual::Spot { position, .. } => Some(position),
            Punctual::Directional { .. } => None,
        }
    }

    /// The unit direction it shines or travels along (None for a point light).
    pub fn direction(&self) -> Option<Vec3> {
        match *self {
            Punctual::Spot { direction, .. } | Punctual::Directional { direction, .. } => Some(direction),
            Punctual::Point { .. } => None,
        }
    }
}
