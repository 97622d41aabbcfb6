//! Alpha cut-outs: glTF `alphaMode` `MASK` (and `BLEND`, treated as `MASK` at cutoff 0.5).
//!
//! A surface point of a masked material is cut out — rays pass through it as if no triangle were
//! there, closest hits and shadow rays alike — where alpha < alphaCutoff, with alpha =
//! baseColorFactor.a × the base-colour texture's alpha at the point (SPEC section 4). The decision
//! is made here, from barycentrics the backends compute with the shared triangle test, so that
//! both backends cut out exactly the same points; `accel` only asks [`Scene::cut_out`].
//!
//! Cost: an opaque material has no [`Cutout`], so opaque scenes trace exactly as before; a masked
//! one reads the alpha its base colour texture already holds, so cut-outs add no texture memory.

use std::path::Path;

use super::{Mesh, Scene};
use crate::bsdf::{Texture, TextureRef};
use crate::error::{Error, Result};

/// glTF's default `alphaCutoff`, and the cutoff `BLEND` materials are given.
pub const DEFAULT_CUTOFF: f32 = 0.5;

/// How a material masks its surface: cut out where `factor × texture alpha < cutoff`.
#[derive(Clone, Debug, PartialEq)]
pub struct Cutout {
    /// alphaCutoff (≥ 0).
    pub cutoff: f32,
    /// baseColorFactor's alpha.
    pub factor: f32,
    /// The base-colour texture, whose alpha (code/max, linear: glTF alpha is not sRGB-encoded) is
    /// read with the base colour's UV set, transform and filter; None when the material has no
    /// base-colour texture (alpha = factor everywhere).
    pub alpha: Option<TextureRef>,
}

impl Cutout {
    /// Alpha at barycentrics (u, v) of triangle `prim` of `mesh`: factor × texture alpha there,
    /// the texture looked up as shading looks up the base colour (`integrator::shading`).
    #[inline]
    pub fn alpha_at(&self, textures: &[Texture], mesh: &Mesh, prim: usize, u: f32, v: f32) -> f32 {
        let Some(t) = self.alpha else { return self.factor };
        let Some(tex) = textures.get(t.index) else { return self.factor };
        match mesh.uv_set_at(t.tex_coord, prim, u, v) {
            Some(uv) => self.factor * tex.sample_alpha(t.uv(uv)),
            None => self.factor,
        }
    }

    /// Whether the point at (u, v) of triangle `prim` of `mesh` is cut out: alpha < cutoff.
    #[inline]
    pub fn cuts(&self, textures: &[Texture], mesh: &Mesh, prim: usize, u: f32, v: f32) -> bool {
        self.alpha_at(textures, mesh, prim, u, v) < self.cutoff
    }
}

/// How one glTF material treats alpha, as read from the file.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mode {
    /// `OPAQUE` (the default): alpha is ignored.
    Opaque,
    /// `MASK` with this cutoff.
    Mask(f32),
    /// `BLEND`: rendered as `MASK` at [`DEFAULT_CUTOFF`].
    Blend,
}

impl Mode {
    /// The mode of a glTF material; a negative or non-finite alphaCutoff is an input error.
    pub fn of(path: &Path, name: &str, m: &gltf::Material) -> Result<Mode> {
        use gltf::material::AlphaMode;
        match m.alpha_mode() {
            AlphaMode::Opaque => Ok(Mode::Opaque),
            AlphaMode::Blend => Ok(Mode::Blend),
            AlphaMode::Mask => {
                let cutoff = m.alpha_cutoff().unwrap_or(DEFAULT_CUTOFF);
                if !(cutoff.is_finite() && cutoff >= 0.0) {
                    return Err(Error::file(
                        path,
                        format!("material \"{name}\": alphaCutoff {cutoff} must be finite and ≥ 0"),
                    ));
                }
                Ok(Mode::Mask(cutoff))
            }
        }
    }

    /// The cutoff to cut out at, None for an opaque material.
    pub fn cutoff(self) -> Option<f32> {
        match self {
            Mode::Opaque => None,
            Mode::Mask(c) => Some(c),
            Mode::Blend => Some(DEFAULT_CUTOFF),
        }
    }
}

/// The one warning for a scene's `BLEND` materials, naming them; None when it has none.
pub fn blend_warning(names: &[String]) -> Option<String> {
    if names.is_empty() {
        return None;
    }
    let list: Vec<String> = names.iter().map(|n| format!("\"{n}\"")).collect();
    Some(format!(
        "alphaMode BLEND is not modelled (no partial transparency): material(s) {} cut out as MASK at \
         alphaCutoff {DEFAULT_CUTOFF}",
        list.join(", ")
    ))
}

impl Scene {
    /// The cut-out of mesh `geom`'s material, None when it is opaque.
    #[inline]
    pub fn cutout(&self, geom: u32) -> Option<&Cutout> {
        let mesh = self.meshes.get(geom as usize)?;
        self.cutouts.get(mesh.material as usize)?.as_ref()
    }

    /// Whether any material of the scene cuts out (else backends trace as if none could).
    #[inline]
    pub fn has_cutouts(&self) -> bool {
        !self.cutouts.is_empty()
    }

    /// Whether the point at barycentrics (u, v) of triangle `prim` of mesh `geom` is cut out:
    /// alpha < alphaCutoff on a masked material; always false on an opaque one.
    #[inline]
    pub fn cut_out(&self, geom: u32, prim: u32, u: f32, v: f32) -> bool {
        match self.cutout(geom) {
            Some(c) => c.cuts(&self.textures, &self.meshes[geom as usize], prim as usize, u, v),
            None => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bsdf::Wrap;
    use glam::{Vec2, Vec3};

    /// A quad (two triangles) with UVs over [0, 1]², of material 0.
    fn quad() -> Mesh {
        let p = vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
        let mut m = Mesh::new(p, vec![[0, 1, 2], [0, 2, 3]], None, 0);
        m.uvs = Some(vec![Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y]);
        m
    }

    #[test]
    fn alpha_is_factor_times_texture_against_the_cutoff() {
        // 2×1 texels: alpha 0 (left half) and 255 (right half), nearest at texel centres.
        let tex = Texture::from_rgba8(2, 1, &[9, 9, 9, 0, 9, 9, 9, 255], 4, Wrap::Repeat, Wrap::Repeat).unwrap();
        let textures = [tex];
        let mesh = quad();
        let c = Cutout { cutoff: 0.5, factor: 0.8, alpha: Some(TextureRef::new(0, 0)) };
        // Triangle 0 (v0, v1, v2): uv = u·(1, 0) + v·(1, 1), exact in f32 for these (u, v).
        // (0.125, 0.125) → uv (0.25, 0.125), the left texel's centre column: alpha 0.
        assert_eq!(c.alpha_at(&textures, &mesh, 0, 0.125, 0.125), 0.0);
        assert!(c.cuts(&textures, &mesh, 0, 0.125, 0.125));
        // (0.5, 0.25) → uv (0.75, 0.25), the right texel's: alpha 0.8 × 1 ≥ 0.5.
        assert_eq!(c.alpha_at(&textures, &mesh, 0, 0.5, 0.25), 0.8);
        assert!(!c.cuts(&textures, &mesh, 0, 0.5, 0.25));
        // Without a texture: factor alone, against the cutoff (strictly below cuts).
        let flat = |factor, cutoff| Cutout { cutoff, factor, alpha: None };
        assert!(!flat(0.3, 0.2).cuts(&textures, &mesh, 1, 0.3, 0.3), "0.3 ≥ 0.2 is kept");
        assert!(flat(0.3, 0.5).cuts(&textures, &mesh, 1, 0.3, 0.3), "0.3 < 0.5 is cut");
        assert!(!flat(0.5, 0.5).cuts(&textures, &mesh, 1, 0.3, 0.3), "alpha = cutoff is kept");
        assert!(!flat(0.0, 0.0).cuts(&textures, &mesh, 1, 0.3, 0.3), "cutoff 0 keeps everything");
    }

    #[test]
    fn blend_warning_names_every_material_once() {
        assert_eq!(blend_warning(&[]), None);
        let w = blend_warning(&["glass".into(), "leaves".into()]).unwrap();
        assert!(w.contains("\"glass\", \"leaves\"") && w.contains("BLEND") && w.contains("0.5"), "{w}");
    }
}
