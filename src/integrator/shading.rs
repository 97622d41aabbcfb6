//! The shading point: what a path needs of the surface it hit — position, geometric normal,
//! shading frame, BRDF and emitted radiance. The mesh interpolates its own vertex data
//! ([`crate::scene::Mesh`]); this layer reads the material's textures there (SPEC section 4:
//! base colour and metallic-roughness per texel before the mapping, the normal map in the
//! tangent frame, emission), turns both normals towards the viewer and builds the BRDF.

use glam::Vec3;

use crate::accel::Hit;
use crate::bsdf::{NormalMap, Phong, TextureRef};
use crate::sampling::Frame;
use crate::scene::{tangents::orthogonal_tangent, Mesh, Scene};
use crate::Rgb;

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
    /// Radiance the surface emits towards the viewer: its emission where the ray meets the
    /// front face (counter-clockwise, [`Hit::ng`]'s side), zero on the back (glTF emitters are
    /// one-sided).
    pub le: Rgb,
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

    /// The texel of `t` at barycentrics (u, v) of triangle `prim`; None without its UVs.
    #[inline]
    fn texel(&self, mesh: &Mesh, t: Option<TextureRef>, prim: usize, u: f32, v: f32) -> Option<Rgb> {
        let t = t?;
        let uv = mesh.uv_set_at(t.tex_coord, prim, u, v)?;
        self.scene.textures.get(t.index).map(|tex| tex.sample(t.uv(uv)))
    }

    /// The shading point of `hit` on a ray travelling along `dir`; None for a degenerate triangle.
    /// Surfaces reflect on both sides: both normals are turned towards the viewer; they emit on
    /// their front side only.
    #[inline]
    pub fn at(&self, hit: &Hit, dir: Vec3) -> Option<ShadingPoint> {
        if hit.ng == Vec3::ZERO {
            return None;
        }
        let mesh = &self.scene.meshes[hit.geom as usize];
        let prim = hit.prim as usize;
        let (u, v) = (hit.u, hit.v);
        let p = mesh.point(prim, u, v);
        let ng = if hit.ng.dot(dir) > 0.0 { -hit.ng } else { hit.ng };
        // The normal as the file orients it, and whether the viewer sees its back.
        let n = match mesh.normal_at(prim, u, v) {
            Some(n) if n != Vec3::ZERO => n,
            _ => hit.ng,
        };
        let flip = n.dot(ng) < 0.0;
        let material = &self.scene.materials[mesh.material as usize];
        let n = match material.normal_map {
            Some(map) => self.normal_mapped(mesh, map, n, prim, u, v).unwrap_or(n),
            None => n,
        };
        let ns = if flip { -n } else { n };
        let phong = if material.brdf_textured() {
            let base = self.texel(mesh, material.base_color_texture, prim, u, v);
            let mr = self.texel(mesh, material.pbr.and(material.metallic_roughness_texture), prim, u, v);
            material.phong_at_texels(base, mr)
        } else {
            self.phongs[mesh.material as usize]
        };
        let le = if hit.ng.dot(dir) < 0.0 { self.emission_on(mesh, prim, u, v) } else { Rgb::ZERO };
        Some(ShadingPoint { p, ng, frame: Frame::from_z(ns), phong, le })
    }

    /// The radiance the front face of triangle `prim` of mesh `mesh` emits at barycentrics
    /// (u, v): the material's emission × its emissive texel (what a hit there sees, so that a
    /// light sample's radiance is the same look-up).
    #[inline]
    pub fn emission(&self, mesh: u32, prim: u32, u: f32, v: f32) -> Rgb {
        self.emission_on(&self.scene.meshes[mesh as usize], prim as usize, u, v)
    }

    /// What a ray in direction `dir` sees emitted at its hit: [`Surfaces::emission`] on a
    /// front face, zero on a back face (glTF emitters are one-sided).
    #[inline]
    pub fn emission_seen(&self, hit: &Hit, dir: Vec3) -> Rgb {
        if hit.ng.dot(dir) < 0.0 {
            self.emission(hit.geom, hit.prim, hit.u, hit.v)
        } else {
            Rgb::ZERO
        }
    }

    #[inline]
    fn emission_on(&self, mesh: &Mesh, prim: usize, u: f32, v: f32) -> Rgb {
        let material = &self.scene.materials[mesh.material as usize];
        match material.emissive_texture {
            Some(_) => material.emission_at(self.texel(mesh, material.emissive_texture, prim, u, v)),
            None => material.emission,
        }
    }

    /// The normal map's normal about the (unit) normal `n`: T·x + B·y + N·z normalised, with T
    /// the vertex tangent made orthogonal to N and B = w·(N × T); None without a tangent frame.
    #[inline]
    fn normal_mapped(&self, mesh: &Mesh, map: NormalMap, n: Vec3, prim: usize, u: f32, v: f32) -> Option<Vec3> {
        let (t, w) = mesh.tangent_at(prim, u, v)?;
        let t = orthogonal_tangent(n, t)?;
        let b = n.cross(t) * w;
        let c = self.texel(mesh, Some(map.texture), prim, u, v)?;
        let m = map.tangent_space(c);
        let out = (t * m.x + b * m.y + n * m.z).normalize_or_zero();
        (out != Vec3::ZERO && out.is_finite()).then_some(out)
    }
}
