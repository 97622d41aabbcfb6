//! The pinhole camera of SPEC section 2: looks down its local −Z with +Y up; `yfov` is vertical.

use glam::{Mat4, Vec3};

/// A perspective camera with an orthonormal frame in world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye position.
    pub position: Vec3,
    /// Unit vector to the image's right.
    pub right: Vec3,
    /// Unit vector to the image's top.
    pub up: Vec3,
    /// Unit viewing direction (the camera's local −Z).
    pub forward: Vec3,
    /// Vertical field of view in radians.
    pub yfov: f32,
}

impl Camera {
    /// The camera a glTF node's world matrix places; scale and shear are removed from its frame.
    pub fn from_world(m: &Mat4, yfov: f32) -> Self {
        let position = m.w_axis.truncate();
        let forward = (-m.z_axis.truncate()).normalize_or(Vec3::NEG_Z);
        let up0 = m.y_axis.truncate();
        let right = forward.cross(up0).normalize_or(Vec3::X);
        let up = right.cross(forward);
        Camera { position, right, up, forward, yfov }
    }

    /// Frames the bounding sphere (centre, radius) from +Z with yfov = 40°, so that the whole
    /// sphere fits the narrower of the two fields of view at the given aspect (width / height).
    pub fn framing(center: Vec3, radius: f32, aspect: f32) -> Self {
        let yfov = 40f32.to_radians();
        let half_v = yfov * 0.5;
        let half_h = (half_v.tan() * aspect).atan();
        let half = half_v.min(half_h);
        let dist = radius.max(1e-6) / half.sin();
        Camera { position: center + Vec3::Z * dist, right: Vec3::X, up: Vec3::Y, forward: Vec3::NEG_Z, yfov }
    }

    /// Unit direction through image point (x, y) in pixels, (0, 0) the top-left corner.
    #[inline]
    pub fn direction(&self, x: f32, y: f32, width: u32, height: u32) -> Vec3 {
        self.direction_with(self.half_tan(), x, y, width, height)
    }

    /// tan(yfov/2), the image plane's half-height at distance 1.
    pub fn half_tan(&self) -> f32 {
        (self.yfov * 0.5).tan()
    }

    /// [`Camera::direction`] with `t` = [`Camera::half_tan`] computed once by the caller.
    #[inline]
    pub fn direction_with(&self, t: f32, x: f32, y: f32, width: u32, height: u32) -> Vec3 {
        let aspect = width as f32 / height as f32;
        let sx = (2.0 * x / width as f32 - 1.0) * t * aspect;
        let sy = (1.0 - 2.0 * y / height as f32) * t;
        (self.forward + sx * self.right + sy * self.up).normalize()
    }
}
