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

use glam::Vec3;
use serde::Deserialize;

mod lights;
mod materials;
mod nodes;

use self::materials::{cutouts, materials, textures};
use self::nodes::Loader;
use super::{EnvironmentRef, Mesh, Scene};
use crate::bsdf::Material;
use crate::error::{catch_input, Error, Result};

/// The extensions embrace models: a file may require these; any other it requires is refused
/// rather than rendered wrongly, and any other it uses is named in a warning.
const MODELLED_EXTENSIONS: &[&str] =
    &["KHR_texture_transform", "KHR_materials_emissive_strength", "KHR_lights_punctual"];

/// The most elements one accessor may have: what the obvhs backend can index (2^27 triangles),
/// and a bound on what a corrupt count can make us allocate.
const MAX_ELEMENTS: usize = 1 << 27;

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
    let mut features = super::Features {
        unmodelled: unmodelled(&doc),
        notes: Vec::new(),
        punctual_lights: punctual_lights(&doc),
        emissive_zero_area: 0,
    };
    let high_uv_sets: usize = materials.iter_mut().map(Material::drop_textures_above_texcoord_1).sum();
    if high_uv_sets > 0 {
        features
            .unmodelled
            .push(format!("textures reading TEXCOORD_2 or above ({high_uv_sets}; rendered without them)"));
    }
    let gscene =
        doc.default_scene().or_else(|| doc.scenes().next()).ok_or_else(|| Error::file(path, "has no scene"))?;
    let light_of = lights::of_nodes(doc.as_json());
    let loader = Loader { path, buffers: &buffers, materials: &materials, light_of: &light_of };
    let found = loader.walk(&gscene, doc.nodes().len())?;
    let (placed_lights, range_warning) = lights::place(path, doc.as_json(), &found.lights)?;
    warnings.extend(range_warning);
    if found.uses_default {
        // glTF 2.0 §3.9.6: the default material is baseColor 1, metallic 1, roughness 1.
        let (m, _) = Material::from_metallic_roughness("default", [1.0; 4], 1.0, 1.0)?;
        materials.push(m);
    }
    features.emissive_zero_area = found.emissive_dropped;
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
        lights: placed_lights,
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
    lights::check(path, &json)?;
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
    out
}

/// The `KHR_lights_punctual` lights the file defines (placed by nodes or not).
pub(super) fn punctual_lights(doc: &gltf::Document) -> usize {
    doc.lights().map_or(0, |l| l.count())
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

/// The root's `extras.environment`, its uri resolved against the file's folder.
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
