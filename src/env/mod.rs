//! Environment maps (temporary minimal version; replaced by the env branch).

use std::path::Path;

use glam::{Vec2, Vec3};

use crate::error::{Error, Result};
use crate::Rgb;

/// Mapping.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mapping {
    /// Equirectangular.
    LatLong,
    /// Probe.
    Angular,
    /// Cross.
    Cube,
}

impl std::str::FromStr for Mapping {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "latlong" => Ok(Mapping::LatLong),
            "angular" => Ok(Mapping::Angular),
            "cube" => Ok(Mapping::Cube),
            _ => Err(format!("unknown mapping {s}")),
        }
    }
}

/// A sample.
pub struct EnvSample {
    /// Direction.
    pub dir: Vec3,
    /// Radiance.
    pub radiance: Rgb,
    /// Pdf (solid angle).
    pub pdf: f32,
}

/// Environment.
pub struct Environment {
    radiance: Rgb,
}

impl Environment {
    /// Uniform.
    pub fn uniform(radiance: Rgb) -> Self {
        Environment { radiance }
    }
    /// Load.
    pub fn load(path: &Path, _m: Mapping, _scale: f32, _rot: f32, _san: bool) -> Result<(Environment, usize)> {
        Err(Error::file(path, "environment maps are not supported yet"))
    }
    /// Radiance.
    pub fn radiance(&self, _dir: Vec3) -> Rgb {
        self.radiance
    }
    /// Sample.
    pub fn sample(&self, u: Vec2) -> Option<EnvSample> {
        let z = 1.0 - 2.0 * u.y;
        let r = (1.0 - z * z).max(0.0).sqrt();
        let phi = 2.0 * std::f32::consts::PI * u.x;
        Some(EnvSample {
            dir: Vec3::new(r * phi.cos(), r * phi.sin(), z),
            radiance: self.radiance,
            pdf: 0.25 / std::f32::consts::PI,
        })
    }
    /// Pdf.
    pub fn pdf(&self, _dir: Vec3) -> f32 {
        0.25 / std::f32::consts::PI
    }
    /// Distribution?
    pub fn has_distribution(&self) -> bool {
        true
    }
    /// Memory.
    pub fn memory_bytes(&self) -> usize {
        0
    }
}
