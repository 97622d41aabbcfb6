//! The shading point: what a path needs of the surface it hit — position, geometric normal,
//! shading frame and BRDF. The mesh interpolates its own vertex data ([`crate::scene::Mesh`]);
//! this layer turns both normals towards the viewer and picks the material's BRDF.

use glam::Vec3;

use crate::accel::Hit;
use crate::bsdf::Phong;
use crate::sampling::Frame;
use crate::scene::Scene;

/// A surface point as the path loop sees it.
pub(crate) struct ShadingPoint {
    /// Position.
    pub p: Vec3,
    /// Unit geometric normal, on the side the ray came from.
    pub ng: Vec3,
    /// Frame about the shading normal (turned to the same side as `ng`).
    pub frame: Frame,
    /// The BRDF there.
    pub phong: Phong,
}

/// The scene's surfaces with each material's BRDF built once where no texture modulates it.
pub(crate) struct Surfaces<'a> {
    scene: &'a Scene,
    phongs: Vec<Phong>,
}

impl<'a> Surfaces<'a> {
    /// The surfaces of `scene`.
    pub fn new(scene: &'a Scene) -> Self {
        Surfaces { scene, phongs: scene.materials.iter().map(|m| m.phong_at(None)).collect() }
    }

    /// The shading point of `hit` on a ray travelling along `dir`; None for a degenerate triangle.
    /// Surfaces are two-sided: both normals are turned towards the viewer.
    #[inline]
    pub fn at(&self, hit: &Hit, dir: Vec3) -> Option<ShadingPoint> {
        if hit.ng == Vec3::ZERO {
            return None;
        }
        let mesh = &self.scene.meshes[hit.geom as usize];
        let prim = hit.prim as usize;
        let p = mesh.point(prim, hit.u, hit.v);
        let ng = if hit.ng.dot(dir) > 0.0 { -hit.ng } else { hit.ng };
        let ns = match mesh.normal_at(prim, hit.u, hit.v) {
            Some(n) if n == Vec3::ZERO => ng,
            Some(n) if n.dot(ng) < 0.0 => -n,
            Some(n) => n,
            None => ng,
        };
        let material = &self.scene.materials[mesh.material as usize];
        let texel = match material.base_color_texture {
            Some(t) => mesh
                .uv_at(prim, hit.u, hit.v)
                .and_then(|st| self.scene.textures.get(t.index).map(|tex| tex.sample_bilinear(st))),
            None => None,
        };
        let phong = match texel {
            Some(_) => material.phong_at(texel),
            None => self.phongs[mesh.material as usize],
        };
        Some(ShadingPoint { p, ng, frame: Frame::from_z(ns), phong })
    }
}
