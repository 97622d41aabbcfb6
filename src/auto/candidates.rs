//! Where `product` is a strategy candidate: a glossy lobe under a map.

use crate::bsdf::{roughness_to_exponent, Material, Texture};
use crate::job::RenderJob;

#[cfg(doc)]
use super::STRATEGIES;

/// The smallest Phong exponent of a specular lobe that makes `product` a strategy candidate: a
/// lobe much broader is about the cosine, where product loses (its standard error was 1.8×
/// mis's at n = 1 on the unshadowed spheres of tests/reference.rs, 0.85× at n = 20, 0.61× at
/// n = 200).
pub const PRODUCT_MIN_EXPONENT: f32 = 10.0;

/// Whether `product` is among `job`'s strategy candidates: a map lights the scene (not the
/// uniform sky, and not a black map, where product falls back to BRDF sampling) and some mesh's
/// material is [`glossy`]. Where it is not, the pilots, their cost and the choice are those of
/// the three [`STRATEGIES`].
pub fn product_is_candidate(job: &RenderJob) -> bool {
    if job.map.is_none() || !job.environment.has_distribution() {
        return false;
    }
    let scene = &job.scene;
    let mut used = vec![false; scene.materials.len()];
    for mesh in &scene.meshes {
        if let Some(u) = used.get_mut(mesh.material as usize) {
            *u = true;
        }
    }
    scene.materials.iter().zip(used).any(|(m, used)| used && glossy(m, &scene.textures))
}

/// Whether `m` has a specular lobe that product sampling can gain on: ρs > 0 in some channel and
/// n ≥ [`PRODUCT_MIN_EXPONENT`] somewhere on the surface — for a pbrMetallicRoughness material
/// with a metallic-roughness texture at its smallest roughness texel (r = factor · texel G, so
/// the texture can only sharpen the factor's lobe), otherwise at its factors.
pub fn glossy(m: &Material, textures: &[Texture]) -> bool {
    let exponent = match (m.pbr, m.metallic_roughness_texture) {
        (Some(pbr), Some(t)) => {
            let g = textures.get(t.index).map_or(1.0, |tex| tex.min_texel().y);
            // NaN (no texel) reads as the sharpest lobe: roughness_to_exponent sends it to 10⁶.
            roughness_to_exponent(pbr.roughness * if g.is_nan() { 0.0 } else { g.clamp(0.0, 1.0) })
        }
        _ => m.exponent,
    };
    m.rho_s.max_element() > 0.0 && exponent >= PRODUCT_MIN_EXPONENT
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bsdf::{ColorSpace, TextureRef, Wrap};

    fn phong(specular: f32, exponent: f32) -> Material {
        Material::from_phong_extras("m", [0.3; 3], [specular; 3], exponent).expect("material").0
    }

    fn pbr(roughness: f32) -> Material {
        Material::from_metallic_roughness("m", [0.8, 0.8, 0.8, 1.0], 0.0, roughness).expect("material").0
    }

    #[test]
    fn glossy_needs_a_specular_lobe_of_exponent_10_or_more() {
        assert!(!glossy(&phong(0.0, 1000.0), &[]), "no specular albedo");
        assert!(!glossy(&phong(0.5, PRODUCT_MIN_EXPONENT * 0.99), &[]), "a broad lobe");
        assert!(glossy(&phong(0.5, PRODUCT_MIN_EXPONENT), &[]));
        assert!(glossy(&phong(0.01, 1e4), &[]));
        // glTF's default material (ρs 1, roughness 1: n = 0) and a rough pbr one are broad.
        assert!(!glossy(&Material::default(), &[]));
        assert!(!glossy(&pbr(0.9), &[]));
        // roughness 0.5: α = 1/4, n = 2/α² − 2 = 30.
        assert!(glossy(&pbr(0.5), &[]));
    }

    #[test]
    fn a_roughness_texture_sharpens_the_factors_lobe_down_to_its_smallest_texel() {
        // G = 255 everywhere but one texel of G = 51 (0.2): roughness 0.9 × 0.2 = 0.18, n ≈ 1900.
        let texels = |low: u8| -> Vec<u8> { [255, 255, 255, 255, 255, low, 255, 255].to_vec() };
        let tex = |low| {
            Texture::from_rgba8(2, 1, &texels(low), 4, Wrap::Repeat, Wrap::Repeat)
                .expect("texture")
                .in_space(ColorSpace::Linear)
        };
        let mut m = pbr(0.9);
        m.metallic_roughness_texture = Some(TextureRef::new(0, 0));
        assert!(glossy(&m, &[tex(51)]));
        assert!(!glossy(&m, &[tex(255)]), "a texture of G = 1 keeps the factor's broad lobe");
        // A texture index the scene lacks: the factors.
        assert!(!glossy(&m, &[]));
    }
}
