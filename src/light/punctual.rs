//! Point, spot and directional lights seen from a shading point (SPEC section 4, Lights): the
//! direction towards the light, how far the shadow ray must reach, and the radiance-like value
//! L such that the light's contribution is f·cos θ·L (they are delta lights: no pdf in solid
//! angle, no MIS).

use glam::Vec3;
use std::f32::consts::PI;

use crate::scene::Punctual;
use crate::{luminance, Rgb};

/// What a delta light sends to one point: from `dir`, over `dist`, the incident value `l`
/// (I/r² for points and spots, E for a directional light).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Incident {
    /// Unit direction from the point towards the light.
    pub dir: Vec3,
    /// Distance to the light (∞ for a directional light).
    pub dist: f32,
    /// Irradiance on a surface facing the light: I(−dir)/r², or E.
    pub l: Rgb,
}

/// glTF's spot falloff t² with t = clamp((cos θ − cos_outer)/(cos_inner − cos_outer), 0, 1), a
/// hard edge at the outer cone when the two are equal.
#[inline]
pub fn spot_falloff(cos_theta: f32, cos_inner: f32, cos_outer: f32) -> f32 {
    if cos_inner <= cos_outer {
        return if cos_theta >= cos_outer { 1.0 } else { 0.0 };
    }
    let t = ((cos_theta - cos_outer) / (cos_inner - cos_outer)).clamp(0.0, 1.0);
    t * t
}

/// The light `light` as seen from `p`; None where it sends nothing there.
pub fn incident(light: &Punctual, p: Vec3) -> Option<Incident> {
    let (dir, dist, l) = match *light {
        Punctual::Point { position, intensity } => {
            let d = position - p;
            let r2 = d.length_squared();
            let dist = r2.sqrt();
            (d / dist, dist, intensity / r2)
        }
        Punctual::Spot { position, direction, intensity, cos_inner, cos_outer } => {
            let d = position - p;
            let r2 = d.length_squared();
            let dist = r2.sqrt();
            let dir = d / dist;
            let falloff = spot_falloff((-dir).dot(direction), cos_inner, cos_outer);
            (dir, dist, intensity * (falloff / r2))
        }
        Punctual::Directional { direction, irradiance } => (-direction, f32::INFINITY, irradiance),
    };
    (l != Rgb::ZERO && l.is_finite() && dir.is_finite() && dist > 0.0).then_some(Incident { dir, dist, l })
}

/// The light's power as light selection estimates it (luminance, W): 4πI for a point, pbrt-v4's
/// 2πI·(1 − (cos_inner + cos_outer)/2) for a spot, and πR²E for a directional light over a
/// scene of bounding radius `radius`.
pub fn power(light: &Punctual, radius: f32) -> f32 {
    match *light {
        Punctual::Point { intensity, .. } => 4.0 * PI * luminance(intensity),
        Punctual::Spot { intensity, cos_inner, cos_outer, .. } => {
            2.0 * PI * luminance(intensity) * (1.0 - 0.5 * (cos_inner + cos_outer)).max(1e-6)
        }
        Punctual::Directional { irradiance, .. } => PI * radius * radius * luminance(irradiance),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spot_falloff_is_one_inside_zero_outside_and_squared_between() {
        let (ci, co) = (0.9f32, 0.8f32);
        assert_eq!(spot_falloff(0.95, ci, co), 1.0);
        assert_eq!(spot_falloff(0.7, ci, co), 0.0);
        assert!((spot_falloff(0.85, ci, co) - 0.25).abs() < 1e-5);
        assert_eq!(spot_falloff(0.8, 0.8, 0.8), 1.0);
        assert_eq!(spot_falloff(0.79, 0.8, 0.8), 0.0);
    }

    #[test]
    fn a_point_light_falls_off_as_the_inverse_square() {
        let light = Punctual::Point { position: Vec3::new(0.0, 2.0, 0.0), intensity: Rgb::splat(8.0) };
        let i = incident(&light, Vec3::ZERO).expect("lit");
        assert_eq!(i.dir, Vec3::Y);
        assert_eq!(i.dist, 2.0);
        assert_eq!(i.l, Rgb::splat(2.0));
    }
}
