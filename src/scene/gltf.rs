//! glTF 2.0 loading (`.gltf` with external or `data:` buffers, and `.glb`), with the validation
//! that keeps every later stage finite (issue 12).
//!
//! What a file may not contain (an input error, exit 2, naming the file and the mesh, primitive
//! and accessor, or the node): accessor data that is not finite (POSITION, NORMAL, TANGENT, and
//! the TEXCOORD set a material samples), of the wrong type, or beyond its buffer; an index out
//! of range; a non-finite transform on a node with a mesh or a camera; a camera whose transform is
//! singular or whose yfov is not in (0, π); a vertex or camera beyond ±[`MAX_COORDINATE`] once
//! placed in the world; a node reached twice (glTF nodes form trees).
//!
//! What is dropped instead, with one warning giving the count: zero-area triangles. They can
//! never be hit, real assets have some, and a node scaled to zero (a common way to hide one)
//! makes all of its triangles zero-area. A singular mesh transform that flattens a mesh into a
//! plane keeps its triangles and uses their geometric normals, which are exact for a flat mesh.
//!
//! Dependency panics on malformed files (gltf-json's validation indexes accessors unchecked)
//! are caught at [`load`] and become input errors; the attribute indices that validation trusts
//! are checked first, so the known case does not panic at all.

use std::io::BufReader;
use std::path::Path;

use glam::{Mat3, Mat4, Vec2, Vec3, Vec4};
use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::Mode;
use serde::Deserialize;

use super::{alpha, Camera, Cutout, EnvironmentRef, Mesh, Scene, MAX_COORDINATE};
use crate::bsdf::texture::{ColorSpace, Filter, Texture, Wrap};
use crate::bsdf::{Material, NormalMap, TextureRef, UvTransform};
use crate::error::{catch_input, Error, Result};
use crate::Rgb;

/// The extensions embrace models: a file may require these; any other it requires is refused
/// rather than rendered wrongly, and any other it uses is named in a warning.
const MODELLED_EXTENSIONS: &[&str] = &["KHR_texture_transform", "KHR_materials_emissive_strength"];

/// The most elements one accessor may have: what the obvhs backend can index (2^27 triangles),
/// and a bound on what a corrupt count can make us allocate.
const MAX_ELEMENTS: usize = 1 << 27;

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

#[derive(Deserialize)]
struct EnvironmentExtras {
    uri: String,
    mapping: Option<String>,
    scale: Option<f32>,
    rotate_deg: Option<f32>,
}

#[derive(Deserialize)]
struct RootExtras {
    environment: Option<EnvironmentExtras>,
}

/// The document, its buffers and its images (each decoded, or why it could not be).
type Import = (gltf::Document, Vec<gltf::buffer::Data>, Vec<std::result::Result<gltf::image::Data, String>>);

/// Loads a scene; a panic inside the glTF or image decoders is an input error about the file.
pub(super) fn load(path: &Path) -> Result<Scene> {
    catch_input(path, "invalid glTF", || load_checked(path))
}

fn load_checked(path: &Path) -> Result<Scene> {
    let (doc, buffers, images) = import(path)?;
    let unsupported: Vec<&str> = doc.extensions_required().filter(|e| !MODELLED_EXTENSIONS.contains(e)).collect();
    if !unsupported.is_empty() {
        return Err(Error::file(path, format!("requires unsupported glTF extension(s): {}", unsupported.join(", "))));
    }
    let mut warnings = Vec::new();
    let mut materials = materials(path, &doc, &mut warnings)?;
    let mut features = super::Features { unmodelled: unmodelled(&doc), notes: Vec::new() };
    let high_uv_sets: usize = materials.iter_mut().map(Material::drop_textures_above_texcoord_1).sum();
    if high_uv_sets > 0 {
        features
            .unmodelled
            .push(format!("textures reading TEXCOORD_2 or above ({high_uv_sets}; rendered without them)"));
    }
    let gscene =
        doc.default_scene().or_else(|| doc.scenes().next()).ok_or_else(|| Error::file(path, "has no scene"))?;
    let loader = Loader { path, buffers: &buffers, materials: &materials };
    let found = loader.walk(&gscene, doc.nodes().len())?;
    if found.uses_default {
        // glTF 2.0 §3.9.6: the default material is baseColor 1, metallic 1, roughness 1.
        let (m, _) = Material::from_metallic_roughness("default", [1.0; 4], 1.0, 1.0)?;
        materials.push(m);
    }
    if found.dropped > 0 {
        warnings.push(format!("dropped {} zero-area triangle(s), which can never be hit", found.dropped));
    }
    if found.meshes.iter().all(|m| m.indices.is_empty()) {
        return Err(Error::file(path, "contains no triangles (of non-zero area) in its default scene"));
    }
    let bounds = bounds(&found.meshes);
    if found.tangents_failed > 0 {
        warnings.push(format!(
            "{} primitive(s) with a normal map have no TANGENT and MikkTSpace could not make tangents \
             (degenerate UVs?); they render without their normal map",
            found.tangents_failed
        ));
    }
    let textures = textures(path, &doc, &images, &mut materials, &mut warnings, &mut features)?;
    let cutouts = cutouts(path, &doc, &materials, &mut warnings)?;
    if materials.iter().any(|m| m.occlusion_texture.is_some()) {
        features
            .notes
            .push("occlusionTexture is ignored by design: a path tracer computes occlusion itself".to_string());
    }
    if !features.unmodelled.is_empty() {
        warnings.push(format!(
            "uses glTF features embrace does not model (rendered without them): {}",
            features.unmodelled.join(", ")
        ));
    }
    let environment = root_environment(path, &doc)?;
    Ok(Scene {
        features,
        path: path.to_path_buf(),
        meshes: found.meshes,
        materials,
        textures,
        cutouts,
        cameras: found.cameras,
        bounds,
        environment,
        warnings,
    })
}

/// Reads the file, checks the indices that gltf-json's validation would follow unchecked, then
/// validates it and reads its buffers and images.
fn import(path: &Path) -> Result<Import> {
    let gltf_err = |e: gltf::Error| Error::file(path, describe(&e));
    let file = std::fs::File::open(path).map_err(|e| Error::file(path, format!("cannot read: {e}")))?;
    let gltf::Gltf { document, blob } =
        gltf::Gltf::from_reader_without_validation(BufReader::new(file)).map_err(gltf_err)?;
    let json = document.into_json();
    check_attribute_indices(path, &json)?;
    let document = gltf::Document::from_json(json).map_err(gltf_err)?;
    let base = path.parent().unwrap_or(Path::new("."));
    let buffers = gltf::import_buffers(&document, Some(base), blob).map_err(gltf_err)?;
    // One by one: an image in a format that cannot be decoded (KTX2, WebP, …) costs its
    // textures (with a warning), not the scene.
    let images = document
        .images()
        .map(|img| gltf::image::Data::from_source(img.source(), Some(base), &buffers).map_err(|e| describe(&e)))
        .collect();
    Ok((document, buffers, images))
}

/// gltf-json 1.4.1 indexes `accessors` with each primitive's POSITION before it checks the index
/// (mesh.rs:151), so an out-of-range one panics inside validation: refuse it here first.
fn check_attribute_indices(path: &Path, json: &gltf::json::Root) -> Result<()> {
    let count = json.accessors.len();
    for (m, mesh) in json.meshes.iter().enumerate() {
        for (p, prim) in mesh.primitives.iter().enumerate() {
            for (semantic, index) in &prim.attributes {
                if index.value() >= count {
                    return Err(Error::file(
                        path,
                        format!(
                            "invalid glTF: mesh {m} primitive {p}: attribute {} names accessor {}, but there are {count}",
                            semantic.to_string(),
                            index.value()
                        ),
                    ));
                }
            }
        }
    }
    Ok(())
}

fn describe(e: &gltf::Error) -> String {
    match e {
        gltf::Error::Io(io) => format!("cannot read: {io}"),
        gltf::Error::Deserialize(d) => format!("not a valid glTF file: {d}"),
        gltf::Error::Validation(v) => {
            let list: Vec<String> = v.iter().take(3).map(|(p, err)| format!("{}: {err}", p.as_str())).collect();
            format!("invalid glTF: {}", list.join("; "))
        }
        other => format!("cannot load glTF: {other}"),
    }
}

/// The file's materials, in order (the default material is appended later if a primitive needs it).
fn materials(path: &Path, doc: &gltf::Document, warnings: &mut Vec<String>) -> Result<Vec<Material>> {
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

/// The glTF features the file uses that embrace does not model, each named once.
fn unmodelled(doc: &gltf::Document) -> Vec<String> {
    let mut out: Vec<String> =
        doc.extensions_used().filter(|e| !MODELLED_EXTENSIONS.contains(e)).map(|e| format!("extension {e}")).collect();
    let morphs = doc.meshes().flat_map(|m| m.primitives()).filter(|p| p.morph_targets().next().is_some()).count();
    if morphs > 0 {
        out.push(format!("morph targets ({morphs} primitive(s); the base mesh is rendered)"));
    }
    if doc.skins().next().is_some() {
        out.push(format!("skins ({}; the bind pose is rendered)", doc.skins().count()));
    }
    if doc.animations().next().is_some() {
        out.push(format!("animations ({}; the rest pose is rendered)", doc.animations().count()));
    }
    let ortho = doc.cameras().filter(|c| !matches!(c.projection(), gltf::camera::Projection::Perspective(_))).count();
    if ortho > 0 {
        out.push(format!("orthographic cameras ({ortho}; skipped)"));
    }
    out
}

/// The world box of every vertex (finite: every vertex was checked against [`MAX_COORDINATE`]).
fn bounds(meshes: &[Mesh]) -> (Vec3, Vec3) {
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    for p in meshes.iter().flat_map(|m| &m.positions) {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    (lo, hi)
}

/// Decodes only the textures some material samples, once per colour space they are read in;
/// their indices are renumbered densely. Also warns for each material some of whose texels
/// break energy conservation (they are scaled per texel when shaded).
fn textures(
    path: &Path,
    doc: &gltf::Document,
    images: &[std::result::Result<gltf::image::Data, String>],
    materials: &mut [Material],
    warnings: &mut Vec<String>,
    features: &mut super::Features,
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
fn cutouts(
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

/// What the walk over the node tree gathers.
#[derive(Default)]
struct Gathered {
    meshes: Vec<Mesh>,
    cameras: Vec<(String, Camera)>,
    /// Some primitive has no material (the glTF default material is then appended).
    uses_default: bool,
    /// Zero-area triangles dropped.
    dropped: usize,
    /// Normal-mapped primitives without TANGENT for which MikkTSpace failed.
    tangents_failed: usize,
}

/// The file being read, and what every primitive needs of it.
struct Loader<'a> {
    path: &'a Path,
    buffers: &'a [gltf::buffer::Data],
    /// The file's own materials; index `len()` is the default material.
    materials: &'a [Material],
}

/// A node and its world matrix.
struct Placed<'a> {
    node: gltf::Node<'a>,
    world: Mat4,
}

impl<'a> Placed<'a> {
    /// `node` under a parent whose world matrix is `parent`.
    fn new(node: gltf::Node<'a>, parent: Mat4) -> Self {
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        Placed { node, world }
    }

    /// "node N" or "node N \"name\"".
    fn name(&self) -> String {
        match self.node.name() {
            Some(n) => format!("node {} \"{n}\"", self.node.index()),
            None => format!("node {}", self.node.index()),
        }
    }
}

/// One primitive's name in messages: mesh (index or name) and primitive index.
struct PrimName<'a>(&'a gltf::Mesh<'a>, &'a gltf::Primitive<'a>);

impl std::fmt::Display for PrimName<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.0.name() {
            Some(n) => write!(f, "mesh \"{n}\" primitive {}", self.1.index()),
            None => write!(f, "mesh {} primitive {}", self.0.index(), self.1.index()),
        }
    }
}

impl Loader<'_> {
    /// Visits the scene's node trees depth-first, in file order.
    fn walk(&self, scene: &gltf::Scene, node_count: usize) -> Result<Gathered> {
        let mut out = Gathered::default();
        let mut seen = vec![false; node_count];
        let mut stack: Vec<Placed> = scene.nodes().map(|node| Placed::new(node, Mat4::IDENTITY)).collect();
        stack.reverse();
        while let Some(at) = stack.pop() {
            // Also ends cycles, and the exponential blow-up of a node listed many times below another.
            match seen.get_mut(at.node.index()) {
                Some(s) if !*s => *s = true,
                _ => {
                    return Err(Error::file(
                        self.path,
                        format!("{} is reached twice (glTF nodes form trees)", at.name()),
                    ))
                }
            }
            self.node(&at, &mut out)?;
            for node in at.node.children().collect::<Vec<_>>().into_iter().rev() {
                stack.push(Placed::new(node, at.world));
            }
        }
        Ok(out)
    }

    /// The camera and mesh a node carries.
    fn node(&self, at: &Placed, out: &mut Gathered) -> Result<()> {
        if (at.node.camera().is_some() || at.node.mesh().is_some()) && !at.world.is_finite() {
            return Err(Error::file(self.path, format!("{} has a non-finite transform", at.name())));
        }
        if let Some(cam) = at.node.camera() {
            out.cameras.extend(self.camera(at, &cam)?);
        }
        if let Some(mesh) = at.node.mesh() {
            for prim in mesh.primitives() {
                self.primitive(&mesh, &prim, at, out)?;
            }
        }
        Ok(())
    }

    /// A perspective camera (orthographic ones are not modelled and skipped).
    fn camera(&self, at: &Placed, cam: &gltf::Camera) -> Result<Option<(String, Camera)>> {
        let gltf::camera::Projection::Perspective(p) = cam.projection() else { return Ok(None) };
        let fail =
            |what: String| Err(Error::file(self.path, format!("{} (camera {}): {what}", at.name(), cam.index())));
        let yfov = p.yfov();
        if !(yfov > 0.0 && yfov < std::f32::consts::PI) {
            return fail(format!("yfov {yfov} is not in (0, π)"));
        }
        let det = Mat3::from_mat4(at.world).determinant();
        if !det.is_normal() {
            return fail("the camera's transform is singular (a zero scale?), so it has no viewing frame".into());
        }
        let camera = Camera::from_world(&at.world, yfov);
        if camera.position.abs().max_element() > MAX_COORDINATE {
            return fail(format!("position {} is beyond ±{MAX_COORDINATE:e}", camera.position));
        }
        let name =
            at.node.name().or(cam.name()).map(str::to_owned).unwrap_or_else(|| format!("node {}", at.node.index()));
        Ok(Some((name, camera)))
    }

    /// Checks one accessor before the gltf reader reads it: its type, its count, and that its
    /// data lies inside its buffer view and buffer (the reader would otherwise return nothing,
    /// or index past them). `label` names it in messages.
    fn accessor(
        &self,
        prim: &PrimName,
        label: &str,
        a: &gltf::Accessor,
        kind: (Dimensions, &[DataType]),
    ) -> Result<()> {
        let fail = |what: String| Err(Error::file(self.path, format!("{prim}: {label}: {what}")));
        let (dims, types) = kind;
        if a.dimensions() != dims || !types.contains(&a.data_type()) {
            return fail(format!("is {:?} of {:?}, expected {dims:?} of {types:?}", a.dimensions(), a.data_type()));
        }
        let count = a.count();
        if count == 0 || count > MAX_ELEMENTS {
            return fail(format!("count {count} is not in 1..={MAX_ELEMENTS}"));
        }
        if let Some(view) = a.view() {
            self.view_holds(&view, a.offset(), count, a.size()).or_else(fail)?;
        }
        // The reader computes `count - 1` for the sparse part too: a count of 0 panics with
        // overflow checks and reads nothing without them.
        if let Some(sparse) = a.sparse() {
            let n = sparse.count();
            if n == 0 || n > count {
                return fail(format!("sparse count {n} is not in 1..={count}"));
            }
            let (indices, values) = (sparse.indices(), sparse.values());
            self.view_holds(&indices.view(), indices.offset(), n, indices.index_type().size())
                .or_else(|what| fail(format!("sparse indices: {what}")))?;
            self.view_holds(&values.view(), values.offset(), n, a.size())
                .or_else(|what| fail(format!("sparse values: {what}")))?;
        }
        Ok(())
    }

    /// Ok when `count` elements of `size` bytes from `offset` lie inside `view` and the view
    /// inside its buffer; else what runs past which end.
    fn view_holds(
        &self,
        view: &gltf::buffer::View,
        offset: usize,
        count: usize,
        size: usize,
    ) -> std::result::Result<(), String> {
        let stride = view.stride().unwrap_or(size);
        // The reader only debug-asserts this (a panic in a test build, overlapping reads without).
        if stride < size {
            return Err(format!(
                "buffer view {} has byte stride {stride}, less than the element size {size}",
                view.index()
            ));
        }
        let end = stride.checked_mul(count - 1).and_then(|n| n.checked_add(offset)).and_then(|n| n.checked_add(size));
        if end.is_none_or(|e| e > view.length()) {
            return Err(format!("{count} elements run past the end of buffer view {}", view.index()));
        }
        let have = self.buffers.get(view.buffer().index()).map_or(0, |b| b.len());
        if view.offset().checked_add(view.length()).is_none_or(|e| e > have) {
            return Err(format!("buffer view {} runs past the end of buffer {}", view.index(), view.buffer().index()));
        }
        Ok(())
    }

    /// The label ("NORMAL (accessor 3)") of a primitive's attribute after checking its accessor,
    /// or None when the primitive has no such attribute.
    fn attribute(
        &self,
        name: &PrimName,
        semantic: gltf::Semantic,
        kind: (Dimensions, &[DataType]),
    ) -> Result<Option<String>> {
        let Some(a) = name.1.get(&semantic) else { return Ok(None) };
        let label = format!("{} (accessor {})", semantic.to_string(), a.index());
        self.accessor(name, &label, &a, kind)?;
        Ok(Some(label))
    }

    /// One primitive in world space, validated; its zero-area triangles are dropped and counted.
    fn primitive(&self, mesh: &gltf::Mesh, prim: &gltf::Primitive, at: &Placed, out: &mut Gathered) -> Result<()> {
        let name = PrimName(mesh, prim);
        if prim.mode() != Mode::Triangles {
            let what = format!("{name}: primitive mode {:?} is not supported (only TRIANGLES)", prim.mode());
            return Err(Error::file(self.path, what));
        }
        let material = match prim.material().index() {
            Some(i) => i as u32,
            None => {
                out.uses_default = true;
                self.materials.len() as u32
            }
        };
        let positions = self.positions(&name, at)?;
        let (indices, dropped) = self.triangles(&name, at, &positions)?;
        out.dropped += dropped;
        let normals = self.normals(&name, at, positions.len())?;
        let mat = self.materials.get(material as usize);
        let normal_map = mat.and_then(|m| m.normal_map);
        let mut tangents = None;
        if let Some(label) = self.attribute(&name, gltf::Semantic::Tangents, (Dimensions::Vec4, &[DataType::F32]))? {
            // A non-finite one marks a corrupt file even where no normal map reads it.
            let raw: Vec<[f32; 4]> = self.reader(prim).read_tangents().into_iter().flatten().collect();
            finite(self.path, &name, &label, raw.iter().copied())?;
            if normal_map.is_some() {
                tangents = Some(self.tangents(&name, &label, at, raw, positions.len())?);
            }
        }
        // Only the UV sets some texture reads are kept.
        let sets = mat.map_or([false; 2], |m| {
            let mut s = [false; 2];
            for t in m.sampled_textures() {
                if let Some(x) = s.get_mut(t.tex_coord as usize) {
                    *x = true;
                }
            }
            s
        });
        let mut uv = [None, None];
        for (k, want) in sets.iter().enumerate() {
            if *want {
                uv[k] = Some(self.uvs(&name, k as u32, positions.len())?);
            }
        }
        if !indices.is_empty() {
            let [uvs, uvs1] = uv;
            let mut mesh = Mesh { uvs, uvs1, tangents, ..Mesh::new(positions, indices, normals, material) };
            if let (Some(nm), None) = (normal_map, &mesh.tangents) {
                if !super::tangents::generate(&mut mesh, nm.texture.tex_coord) {
                    out.tangents_failed += 1;
                }
            }
            out.meshes.push(mesh);
        }
        Ok(())
    }

    /// TANGENT in world space: xyz through the node's matrix (normalised), w (the bitangent's
    /// sign) negated by a mirroring transform, which reverses the frame's handedness.
    fn tangents(&self, name: &PrimName, label: &str, at: &Placed, raw: Vec<[f32; 4]>, n: usize) -> Result<Vec<Vec4>> {
        if raw.len() != n {
            return Err(Error::file(self.path, format!("{name}: {label}: {} tangents for {n} positions", raw.len())));
        }
        let m = Mat3::from_mat4(at.world);
        let sign = if m.determinant() < 0.0 { -1.0 } else { 1.0 };
        Ok(raw
            .into_iter()
            .map(|t| {
                let w = if t[3] < 0.0 { -sign } else { sign };
                (m * Vec3::new(t[0], t[1], t[2])).normalize_or_zero().extend(w)
            })
            .collect())
    }

    /// A reader of the primitive's accessors over the file's buffers.
    fn reader<'s>(
        &'s self,
        prim: &'s gltf::Primitive<'s>,
    ) -> gltf::mesh::Reader<'s, 's, impl Clone + Fn(gltf::Buffer<'s>) -> Option<&'s [u8]>> {
        prim.reader(|b| self.buffers.get(b.index()).map(|d| &d.0[..]))
    }

    /// POSITION, finite, placed in the world, within ±[`MAX_COORDINATE`].
    fn positions(&self, name: &PrimName, at: &Placed) -> Result<Vec<Vec3>> {
        let Some(label) = self.attribute(name, gltf::Semantic::Positions, (Dimensions::Vec3, &[DataType::F32]))? else {
            return Err(Error::file(self.path, format!("{name}: has no POSITION attribute")));
        };
        let raw: Vec<[f32; 3]> = self.reader(name.1).read_positions().into_iter().flatten().collect();
        finite(self.path, name, &label, raw.iter().copied())?;
        let positions: Vec<Vec3> = raw.into_iter().map(|p| at.world.transform_point3(Vec3::from(p))).collect();
        match positions.iter().find(|p| !p.abs().cmple(Vec3::splat(MAX_COORDINATE)).all()) {
            Some(p) => Err(Error::file(
                self.path,
                format!("{name}: {label}: under {} a vertex lands at {p}, beyond ±{MAX_COORDINATE:e}", at.name()),
            )),
            None => Ok(positions),
        }
    }

    /// The triangles (indices checked against the vertex count), counter-clockwise in the world,
    /// without the zero-area ones, whose number is returned too.
    fn triangles(&self, name: &PrimName, at: &Placed, positions: &[Vec3]) -> Result<(Vec<[u32; 3]>, usize)> {
        let n = positions.len();
        let fail = |what: String| Err(Error::file(self.path, format!("{name}: {what}")));
        let flat: Vec<u32> = match name.1.indices() {
            Some(a) => {
                let label = format!("indices (accessor {})", a.index());
                self.accessor(name, &label, &a, (Dimensions::Scalar, &[DataType::U8, DataType::U16, DataType::U32]))?;
                self.reader(name.1).read_indices().map(|ix| ix.into_u32().collect()).unwrap_or_default()
            }
            None => (0..n as u32).collect(),
        };
        if !flat.len().is_multiple_of(3) {
            return fail(format!("{} indices is not a multiple of 3", flat.len()));
        }
        if let Some(bad) = flat.iter().find(|&&i| i as usize >= n) {
            return fail(format!("index {bad} is out of range ({n} vertices)"));
        }
        // A mirroring transform turns counter-clockwise faces clockwise: swap two corners so that
        // the geometric normal keeps pointing outward, as the glTF spec asks.
        let mirrored = Mat3::from_mat4(at.world).determinant() < 0.0;
        let mut indices = Vec::with_capacity(flat.len() / 3);
        for c in flat.chunks_exact(3) {
            let tri = if mirrored { [c[0], c[2], c[1]] } else { [c[0], c[1], c[2]] };
            let [a, b, c] = tri.map(|i| positions[i as usize]);
            // Finite: every corner is within ±MAX_COORDINATE, so the product is below 1e25.
            if (b - a).cross(c - a) != Vec3::ZERO {
                indices.push(tri);
            }
        }
        let dropped = flat.len() / 3 - indices.len();
        Ok((indices, dropped))
    }

    /// The file's normals in world space, if it has them and the transform has an inverse; a
    /// singular transform flattens the mesh into a plane, whose geometric normals are exact.
    fn normals(&self, name: &PrimName, at: &Placed, n: usize) -> Result<Option<Vec<Vec3>>> {
        let Some(label) = self.attribute(name, gltf::Semantic::Normals, (Dimensions::Vec3, &[DataType::F32]))? else {
            return Ok(None);
        };
        let raw: Vec<[f32; 3]> = self.reader(name.1).read_normals().into_iter().flatten().collect();
        finite(self.path, name, &label, raw.iter().copied())?;
        if raw.len() != n {
            return Err(Error::file(self.path, format!("{name}: {label}: {} normals for {n} positions", raw.len())));
        }
        let normal_matrix = Mat3::from_mat4(at.world).inverse().transpose();
        if !normal_matrix.is_finite() {
            return Ok(None);
        }
        Ok(Some(raw.into_iter().map(|q| (normal_matrix * Vec3::from(q)).normalize_or_zero()).collect()))
    }

    /// TEXCOORD_`set`, which the primitive's material samples.
    fn uvs(&self, name: &PrimName, set: u32, n: usize) -> Result<Vec<Vec2>> {
        let kind = (Dimensions::Vec2, &[DataType::F32, DataType::U8, DataType::U16][..]);
        let Some(label) = self.attribute(name, gltf::Semantic::TexCoords(set), kind)? else {
            return Err(Error::file(self.path, format!("{name}: material needs TEXCOORD_{set}, which is missing")));
        };
        let uvs: Vec<[f32; 2]> =
            self.reader(name.1).read_tex_coords(set).map(|t| t.into_f32().collect()).unwrap_or_default();
        finite(self.path, name, &label, uvs.iter().copied())?;
        if uvs.len() != n {
            return Err(Error::file(
                self.path,
                format!("{name}: {label}: {} texture coordinates for {n} positions", uvs.len()),
            ));
        }
        Ok(uvs.into_iter().map(Vec2::from).collect())
    }
}

/// Input error naming the first non-finite element of an attribute.
fn finite<const N: usize>(
    path: &Path,
    name: &PrimName,
    label: &str,
    values: impl IntoIterator<Item = [f32; N]>,
) -> Result<()> {
    match values.into_iter().enumerate().find(|(_, v)| !v.iter().all(|c| c.is_finite())) {
        Some((i, v)) => Err(Error::file(path, format!("{name}: {label}: element {i} is not finite ({v:?})"))),
        None => Ok(()),
    }
}

fn root_environment(path: &Path, doc: &gltf::Document) -> Result<Option<EnvironmentRef>> {
    let Some(raw) = doc.as_json().extras.as_ref() else {
        return Ok(None);
    };
    let root: RootExtras =
        serde_json::from_str(raw.get()).map_err(|e| Error::file(path, format!("malformed root extras: {e}")))?;
    let Some(e) = root.environment else {
        return Ok(None);
    };
    if e.scale.is_some_and(|s| !s.is_finite() || s < 0.0) {
        return Err(Error::file(path, "extras.environment.scale must be a finite number ≥ 0"));
    }
    if e.rotate_deg.is_some_and(|r| !r.is_finite()) {
        return Err(Error::file(path, "extras.environment.rotate_deg must be finite"));
    }
    Ok(Some(EnvironmentRef {
        path: path.parent().unwrap_or(Path::new(".")).join(e.uri),
        mapping: e.mapping.map(|m| m.parse()).transpose().map_err(|err: Error| Error::file(path, err))?,
        scale: e.scale,
        rotate_deg: e.rotate_deg,
    }))
}
