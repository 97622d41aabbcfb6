//! glTF materials onto the Phong BRDF (pbrMetallicRoughness or `extras.phong`), their texture
//! references (with `KHR_texture_transform`), the textures they sample and their alpha cut-outs.

use std::path::Path;

use serde::Deserialize;

use crate::bsdf::texture::{ColorSpace, Filter, Texture, Wrap};
use crate::bsdf::{Material, NormalMap, TextureRef, UvTransform};
use crate::error::{Error, Result};
use crate::scene::{alpha, Cutout};
use crate::Rgb;

#[derive(Deserialize)]
struct PhongExtras {
    diffuse: Option<[f32; 3]>,
    specular: Option<[f32; 3]>,
    exponent: Option<f32>,
}

#[derive(Deserialize)]
struct MaterialExtras {
    phong: Option<PhongExtras>,
}

/// The file's materials, in order (the default material is appended later if a primitive needs it).
pub(super) fn materials(path: &Path, doc: &gltf::Document, warnings: &mut Vec<String>) -> Result<Vec<Material>> {
    let mut out = Vec::with_capacity(doc.materials().len() + 1);
    for (i, m) in doc.materials().enumerate() {
        let name = m.name().map(str::to_owned).unwrap_or_else(|| format!("material {i}"));
        let (mat, warn) = material(path, &name, &m)?;
        warnings.extend(warn);
        out.push(mat);
    }
    Ok(out)
}

fn material(path: &Path, name: &str, m: &gltf::Material) -> Result<(Material, Option<String>)> {
    let extras: Option<MaterialExtras> = match m.extras() {
        Some(raw) => serde_json::from_str(raw.get())
            .map_err(|e| Error::file(path, format!("material \"{name}\": malformed extras: {e}")))?,
        None => None,
    };
    let pbr = m.pbr_metallic_roughness();
    let base = pbr.base_color_factor();
    let (mut mat, warn) = match extras.and_then(|x| x.phong) {
        Some(ph) => Material::from_phong_extras(
            name,
            ph.diffuse.unwrap_or([0.0; 3]),
            ph.specular.unwrap_or([0.0; 3]),
            ph.exponent.unwrap_or(0.0),
        )
        .map_err(|e| Error::file(path, e))?,
        None => Material::from_metallic_roughness(name, base, pbr.metallic_factor(), pbr.roughness_factor())
            .map_err(|e| Error::file(path, e))?,
    };
    let what = |kind: &str, e: String| Error::file(path, format!("material \"{name}\": {kind}: {e}"));
    mat.base_color_texture =
        pbr.base_color_texture().map(|i| info_ref(&i)).transpose().map_err(|e| what("baseColorTexture", e))?;
    mat.metallic_roughness_texture = pbr
        .metallic_roughness_texture()
        .map(|i| info_ref(&i))
        .transpose()
        .map_err(|e| what("metallicRoughnessTexture", e))?;
    mat.emissive_texture =
        m.emissive_texture().map(|i| info_ref(&i)).transpose().map_err(|e| what("emissiveTexture", e))?;
    if let Some(n) = m.normal_texture() {
        let texture = raw_ref(n.texture().index(), n.tex_coord(), n.extension_value("KHR_texture_transform"))
            .map_err(|e| what("normalTexture", e))?;
        let scale = n.scale();
        if !scale.is_finite() {
            return Err(what("normalTexture", format!("scale {scale} is not finite")));
        }
        mat.normal_map = Some(NormalMap { texture, scale });
    }
    if let Some(o) = m.occlusion_texture() {
        mat.occlusion_texture = Some(
            raw_ref(o.texture().index(), o.tex_coord(), o.extension_value("KHR_texture_transform"))
                .map_err(|e| what("occlusionTexture", e))?,
        );
    }
    let factor = m.emissive_factor();
    let strength = m.emissive_strength().unwrap_or(1.0);
    check_emission(factor, strength).map_err(|e| Error::file(path, format!("material \"{name}\": {e}")))?;
    mat.emission = Rgb::from_array(factor) * strength;
    Ok((mat, warn))
}

/// emissiveFactor must be finite and ≥ 0, and so must the emissive strength.
fn check_emission(factor: [f32; 3], strength: f32) -> std::result::Result<(), String> {
    if !factor.iter().all(|x| x.is_finite() && *x >= 0.0) {
        return Err(format!("emissiveFactor {factor:?} must be finite and non-negative"));
    }
    if !(strength.is_finite() && strength >= 0.0) {
        return Err(format!("KHR_materials_emissive_strength {strength} must be finite and ≥ 0"));
    }
    if !factor.iter().all(|x| (x * strength).is_finite()) {
        return Err(format!("emissiveFactor {factor:?} × emissive strength {strength} overflows"));
    }
    Ok(())
}

/// The extension's fields as a file writes them (each optional, glTF defaults below).
#[derive(Deserialize)]
#[serde(rename_all = "camelCase")]
struct RawTransform {
    offset: Option<[f32; 2]>,
    rotation: Option<f32>,
    scale: Option<[f32; 2]>,
    tex_coord: Option<u32>,
}

/// A texture reference with its transform; the transform's `texCoord` overrides the set.
fn make_ref(index: usize, tex_coord: u32, t: Option<RawTransform>) -> std::result::Result<TextureRef, String> {
    let Some(t) = t else { return Ok(TextureRef::new(index, tex_coord)) };
    let (offset, rotation, scale) =
        (t.offset.unwrap_or([0.0; 2]), t.rotation.unwrap_or(0.0), t.scale.unwrap_or([1.0; 2]));
    if !(offset.iter().chain(&scale).all(|x| x.is_finite()) && rotation.is_finite()) {
        return Err(format!(
            "KHR_texture_transform offset {offset:?}, rotation {rotation}, scale {scale:?} must be finite"
        ));
    }
    Ok(TextureRef {
        index,
        tex_coord: t.tex_coord.unwrap_or(tex_coord),
        transform: Some(UvTransform::new(offset, rotation, scale)),
    })
}

/// A `textureInfo` (base colour, metallic-roughness, emissive).
fn info_ref(info: &gltf::texture::Info) -> std::result::Result<TextureRef, String> {
    let t = info.texture_transform().map(|t| RawTransform {
        offset: Some(t.offset()),
        rotation: Some(t.rotation()),
        scale: Some(t.scale()),
        tex_coord: t.tex_coord(),
    });
    make_ref(info.texture().index(), info.tex_coord(), t)
}

/// A normal or occlusion texture, whose transform the gltf crate leaves as JSON.
fn raw_ref(index: usize, tex_coord: u32, ext: Option<&serde_json::Value>) -> std::result::Result<TextureRef, String> {
    let t = ext
        .map(|v| serde_json::from_value::<RawTransform>(v.clone()))
        .transpose()
        .map_err(|e| format!("malformed KHR_texture_transform: {e}"))?;
    make_ref(index, tex_coord, t)
}

/// Decodes only the textures some material samples, once per colour space they are read in;
/// their indices are renumbered densely. Also warns for each material some of whose texels
/// break energy conservation (they are scaled per texel when shaded).
pub(super) fn textures(
    path: &Path,
    doc: &gltf::Document,
    images: &[std::result::Result<gltf::image::Data, String>],
    materials: &mut [Material],
    warnings: &mut Vec<String>,
    features: &mut crate::scene::Features,
) -> Result<Vec<Texture>> {
    let mut textures = Vec::new();
    let mut remap = std::collections::HashMap::new();
    let mut undecodable = std::collections::BTreeMap::new();
    for m in materials.iter_mut() {
        // Under extras.phong the metallic-roughness texture is listed but never read.
        let mut refs = [
            (m.base_color_texture, ColorSpace::Srgb),
            (m.pbr.and(m.metallic_roughness_texture), ColorSpace::Linear),
            (m.normal_map.map(|n| n.texture), ColorSpace::Linear),
            (m.emissive_texture, ColorSpace::Srgb),
        ];
        for (t, space) in refs.iter_mut() {
            let Some(r) = t.as_mut() else { continue };
            let slot = match remap.get(&(r.index, *space)) {
                Some(&slot) => slot,
                None => {
                    let slot = match texture(path, doc, images, r.index)? {
                        Ok(tex) => {
                            textures.push(tex.in_space(*space));
                            Some(textures.len() - 1)
                        }
                        Err(why) => {
                            undecodable.insert(r.index, why);
                            None
                        }
                    };
                    remap.insert((r.index, *space), slot);
                    slot
                }
            };
            match slot {
                Some(slot) => r.index = slot,
                None => *t = None,
            }
        }
        let [(base, _), (mr, _), (normal, _), (emissive, _)] = refs;
        m.base_color_texture = base;
        if m.pbr.is_some() {
            m.metallic_roughness_texture = mr;
        }
        m.normal_map = m.normal_map.and_then(|n| normal.map(|texture| crate::bsdf::NormalMap { texture, ..n }));
        m.emissive_texture = emissive;
        if m.brdf_textured() {
            let max_base = m.base_color_texture.map_or(Rgb::ONE, |t| textures[t.index].max_texel());
            let min_metallic = match (m.pbr, m.metallic_roughness_texture) {
                (Some(_), Some(t)) => textures[t.index].min_texel().z,
                _ => 1.0,
            };
            warnings.extend(m.texel_conservation_warning(m.worst_reflectance(max_base, min_metallic)));
        }
    }
    for (index, why) in undecodable {
        features.unmodelled.push(format!("texture {index} (its image cannot be decoded: {why})"));
    }
    Ok(textures)
}

/// The cut-out of each material by index (alphaMode MASK, or BLEND with one warning naming them
/// all); empty when every material is opaque. Its alpha is the base colour texture's own (already
/// decoded, transformed and filtered as the base colour is), so cut-outs add no texture memory.
pub(super) fn cutouts(
    path: &Path,
    doc: &gltf::Document,
    materials: &[Material],
    warnings: &mut Vec<String>,
) -> Result<Vec<Option<Cutout>>> {
    let mut out = Vec::new();
    let mut blended = Vec::new();
    for (i, m) in doc.materials().enumerate() {
        let name = m.name().map(str::to_owned).unwrap_or_else(|| format!("material {i}"));
        let mode = alpha::Mode::of(path, &name, &m)?;
        if mode == alpha::Mode::Blend {
            blended.push(name.clone());
        }
        let Some(cutoff) = mode.cutoff() else { continue };
        let pbr = m.pbr_metallic_roughness();
        let factor = pbr.base_color_factor()[3];
        if !(0.0..=1.0).contains(&factor) {
            return Err(Error::file(
                path,
                format!("material \"{name}\": baseColorFactor alpha {factor} must be in [0, 1]"),
            ));
        }
        // None also where the texture's image could not be decoded (named in a warning then).
        let alpha = materials.get(i).and_then(|m| m.base_color_texture);
        out.resize(i + 1, None);
        out[i] = Some(Cutout { cutoff, factor, alpha });
    }
    warnings.extend(alpha::blend_warning(&blended));
    Ok(out)
}

/// A glTF sampler's filter: its magFilter, else its minFilter without the mipmap part, else LINEAR.
fn filter(s: &gltf::texture::Sampler) -> Filter {
    use gltf::texture::{MagFilter, MinFilter};
    match (s.mag_filter(), s.min_filter()) {
        (Some(MagFilter::Nearest), _) => Filter::Nearest,
        (Some(MagFilter::Linear), _) => Filter::Linear,
        (None, Some(MinFilter::Nearest | MinFilter::NearestMipmapNearest | MinFilter::NearestMipmapLinear)) => {
            Filter::Nearest
        }
        _ => Filter::Linear,
    }
}

/// Texture `index` decoded, or (inner Err) why its image cannot be: a format the decoders do not
/// read, or pixels in a layout textures do not have.
fn texture(
    path: &Path,
    doc: &gltf::Document,
    images: &[std::result::Result<gltf::image::Data, String>],
    index: usize,
) -> Result<std::result::Result<Texture, String>> {
    use gltf::image::Format;
    use gltf::texture::WrappingMode;
    let tex = doc.textures().nth(index).ok_or_else(|| Error::file(path, format!("texture {index} does not exist")))?;
    let img = match images.get(tex.source().index()) {
        Some(Ok(img)) => img,
        Some(Err(why)) => return Ok(Err(format!("image {}: {why}", tex.source().index()))),
        None => return Err(Error::file(path, format!("texture {index}: image {} missing", tex.source().index()))),
    };
    let wrap = |m: WrappingMode| match m {
        WrappingMode::ClampToEdge => Wrap::ClampToEdge,
        WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,
        WrappingMode::Repeat => Wrap::Repeat,
    };
    let (ws, wt) = (wrap(tex.sampler().wrap_s()), wrap(tex.sampler().wrap_t()));
    let channels8 = match img.format {
        Format::R8 => Some(1),
        Format::R8G8 => Some(2),
        Format::R8G8B8 => Some(3),
        Format::R8G8B8A8 => Some(4),
        _ => None,
    };
    let channels16 = match img.format {
        Format::R16 => Some(1),
        Format::R16G16 => Some(2),
        Format::R16G16B16 => Some(3),
        Format::R16G16B16A16 => Some(4),
        _ => None,
    };
    let what = |e| Error::file(path, format!("texture {index}: {e}"));
    let f = filter(&tex.sampler());
    if let Some(c) = channels8 {
        return Texture::from_rgba8(img.width, img.height, &img.pixels, c, ws, wt)
            .map(|t| Ok(t.with_filter(f)))
            .map_err(what);
    }
    if let Some(c) = channels16 {
        let words: Vec<u16> = img.pixels.chunks_exact(2).map(|b| u16::from_le_bytes([b[0], b[1]])).collect();
        return Texture::from_rgba16(img.width, img.height, &words, c, ws, wt)
            .map(|t| Ok(t.with_filter(f)))
            .map_err(what);
    }
    Ok(Err(format!("image {}: pixel format {:?} is not supported", tex.source().index(), img.format)))
}
