//! The camera of SPEC section 2: looks down its local −Z with +Y up; `yfov` is vertical. A
//! perspective camera is a pinhole; an orthographic one (glTF `orthographic`) sends parallel rays
//! from a window of half-height `ymag` (its half-width follows the image's aspect ratio).

use glam::{Mat4, Vec3};

/// Direction the default framing looks from, towards the scene's centre: a three-quarter view
/// from above (x right, y up, z towards the viewer), so that an axis-aligned box shows three faces.
pub const FRAMING_FROM: Vec3 = Vec3::new(1.0, 0.8, 1.6);

/// A camera with an orthonormal frame in world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye position (the centre of the window for an orthographic camera).
    pub position: Vec3,
    /// Unit vector to the image's right.
    pub right: Vec3,
    /// Unit vector to the image's top.
    pub up: Vec3,
    /// Unit viewing direction (the camera's local −Z).
    pub forward: Vec3,
    /// Vertical field of view in radians (of a perspective camera).
    pub yfov: f32,
    /// Half-height of the view of an orthographic camera (glTF `ymag`), in world units; None
    /// for a perspective camera.
    pub ortho: Option<f32>,
}

impl Camera {
    /// The camera a glTF node's world matrix places; scale and shear are removed from its frame.
    pub fn from_world(m: &Mat4, yfov: f32) -> Self {
        let position = m.w_axis.truncate();
        let forward = (-m.z_axis.truncate()).normalize_or(Vec3::NEG_Z);
        let up0 = m.y_axis.truncate();
        let right = forward.cross(up0).normalize_or(Vec3::X);
        let up = right.cross(forward);
        Camera { position, right, up, forward, yfov, ortho: None }
    }

    /// A perspective camera at `eye` looking at `target`, with `up` as the image's up as far as
    /// it is not along the view; None when eye and target coincide or up is along the view.
    pub fn look_at(eye: Vec3, target: Vec3, up: Vec3, yfov: f32) -> Option<Self> {
        let forward = (target - eye).try_normalize()?;
        let right = forward.cross(up).try_normalize()?;
        let up = right.cross(forward);
        Some(Camera { position: eye, right, up, forward, yfov, ortho: None })
    }

    /// Frames the bounding sphere (centre, radius) from [`FRAMING_FROM`] with vertical field of
    /// view `yfov`, so that the whole sphere fits the narrower of the two fields of view at the
    /// given aspect (width / height).
    pub fn framing(center: Vec3, radius: f32, aspect: f32, yfov: f32) -> Self {
        let half_v = yfov * 0.5;
        let half_h = (half_v.tan() * aspect).atan();
        let half = half_v.min(half_h);
        let dist = radius.max(1e-6) / half.sin();
        let from = FRAMING_FROM.normalize();
        let forward = -from;
        let right = forward.cross(Vec3::Y).normalize();
        let up = right.cross(forward);
        Camera { position: center + from * dist, right, up, forward, yfov, ortho: None }
    }

    /// Unit direction through image point (x, y) in pixels, (0, 0) the top-left corner.
    #[inline]
    pub fn direction(&self, x: f32, y: f32, width: u32, height: u32) -> Vec3 {
        self.ray_with(self.half_tan(), x, y, width, height).1
    }

    /// tan(yfov/2), the image plane's half-height at distance 1 (the window's half-height for
    /// an orthographic camera).
    pub fn half_tan(&self) -> f32 {
        match self.ortho {
            Some(h) => h,
            None => (self.yfov * 0.5).tan(),
        }
    }

    /// The origin and unit direction of the ray through image point (x, y), with `t` =
    /// [`Camera::half_tan`] computed once by the caller: from the eye through the image plane
    /// (perspective), or along `forward` from the window's point (orthographic).
    #[inline]
    pub fn ray_with(&self, t: f32, x: f32, y: f32, width: u32, height: u32) -> (Vec3, Vec3) {
        let aspect = width as f32 / height as f32;
        let sx = (2.0 * x / width as f32 - 1.0) * t * aspect;
        let sy = (1.0 - 2.0 * y / height as f32) * t;
        match self.ortho {
            Some(_) => (self.position + sx * self.right + sy * self.up, self.forward),
            None => (self.position, (self.forward + sx * self.right + sy * self.up).normalize()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn framing_sees_three_faces_of_a_box_from_above() {
        let c = Camera::framing(Vec3::ZERO, 1.0, 1.0, 40f32.to_radians());
        // Looking down (from above), and from +x and +z: the +x, +y and +z faces face the eye.
        assert!(c.position.x > 0.0 && c.position.y > 0.0 && c.position.z > 0.0, "{c:?}");
        assert!((c.forward + c.position.normalize()).length() < 1e-6);
        assert!(c.up.y > 0.0 && c.right.y.abs() < 1e-6, "the horizon stays level: {c:?}");
        let d = c.position.length();
        assert!((d * (20f32.to_radians()).sin() - 1.0).abs() < 1e-5, "the sphere fits the view: {d}");
    }

    #[test]
    fn look_at_refuses_degenerate_views() {
        assert!(Camera::look_at(Vec3::ONE, Vec3::ONE, Vec3::Y, 0.7).is_none());
        assert!(Camera::look_at(Vec3::ZERO, Vec3::Y, Vec3::Y, 0.7).is_none());
        let c = Camera::look_at(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO, Vec3::Y, 0.7).expect("a view");
        assert_eq!((c.forward, c.right, c.up), (Vec3::NEG_Z, Vec3::X, Vec3::Y));
    }

    #[test]
    fn orthographic_rays_are_parallel_from_the_window() {
        let mut c = Camera::look_at(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO, Vec3::Y, 0.7).expect("a view");
        c.ortho = Some(2.0);
        let t = c.half_tan();
        let (o0, d0) = c.ray_with(t, 0.0, 0.0, 200, 100);
        let (o1, d1) = c.ray_with(t, 200.0, 100.0, 200, 100);
        assert_eq!((d0, d1), (Vec3::NEG_Z, Vec3::NEG_Z));
        assert_eq!(o0, Vec3::new(-4.0, 2.0, 5.0));
        assert_eq!(o1, Vec3::new(4.0, -2.0, 5.0));
    }
}
