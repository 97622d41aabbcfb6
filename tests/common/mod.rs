//! Helpers shared by the integration tests: temporary scenes and the shared assets folder.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use embrace::scene::procedural::{uv_sphere, write_glb, MaterialData, SceneSpec};
use glam::Vec3;

/// `../shared/assets/<rel>` if present; otherwise prints why the caller falls back or skips.
pub fn asset(rel: &str) -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/assets").join(rel);
    if p.exists() {
        Some(p)
    } else {
        eprintln!("note: asset {} is absent", p.display());
        None
    }
}

/// A flat-shaded diffuse sphere of radius 1 at the origin (ρd = `albedo`, no specular), no camera.
pub fn furnace_sphere(dir: &Path, albedo: f32) -> PathBuf {
    let spec = SceneSpec {
        meshes: vec![uv_sphere(Vec3::ZERO, 1.0, 24, 48, false, 0)],
        materials: vec![MaterialData::phong("diffuse", [albedo; 3], [0.0; 3], 0.0)],
        ..Default::default()
    };
    let path = dir.join("furnace.glb");
    write_glb(&spec, &path).expect("write test scene");
    path
}

/// The path of the built `embrace` binary.
pub fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_embrace")
}

/// Gives mesh `mesh` of a scene from [`embrace::scene::procedural::to_gltf`] the texture
/// coordinates `uvs` (TEXCOORD_0), and material `material` a base-colour texture of `w`×`h` RGBA8
/// texels (an embedded PNG, row 0 at v = 0), nearest-filtered when `nearest`.
#[allow(clippy::too_many_arguments)]
pub fn add_base_color_texture(
    json: &mut serde_json::Value,
    bin: &mut Vec<u8>,
    mesh: usize,
    uvs: &[[f32; 2]],
    material: usize,
    (w, h): (u32, u32),
    rgba: &[u8],
    nearest: bool,
) {
    use image::ImageEncoder;
    use serde_json::json;
    let view = |json: &mut serde_json::Value, bin: &mut Vec<u8>, bytes: &[u8]| {
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        let views = json["bufferViews"].as_array_mut().expect("bufferViews");
        views.push(json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len()}));
        bin.extend_from_slice(bytes);
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        json["buffers"][0]["byteLength"] = json!(bin.len());
        json["bufferViews"].as_array().map_or(0, Vec::len) - 1
    };
    let uv_bytes: Vec<u8> = uvs.iter().flatten().flat_map(|f| f.to_le_bytes()).collect();
    let v = view(json, bin, &uv_bytes);
    let accessors = json["accessors"].as_array_mut().expect("accessors");
    accessors.push(json!({"bufferView": v, "componentType": 5126, "count": uvs.len(), "type": "VEC2"}));
    let a = accessors.len() - 1;
    json["meshes"][mesh]["primitives"][0]["attributes"]["TEXCOORD_0"] = json!(a);
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(rgba, w, h, image::ExtendedColorType::Rgba8)
        .expect("encode png");
    let v = view(json, bin, &png);
    let mut push = |key: &str, item: serde_json::Value| {
        if json.get(key).is_none() {
            json[key] = json!([]);
        }
        let list = json[key].as_array_mut().expect("array");
        list.push(item);
        list.len() - 1
    };
    let img = push("images", json!({"bufferView": v, "mimeType": "image/png"}));
    let filter = if nearest { 9728 } else { 9729 };
    let sampler = push("samplers", json!({"magFilter": filter, "minFilter": filter, "wrapS": 33071, "wrapT": 33071}));
    let tex = push("textures", json!({"source": img, "sampler": sampler}));
    json["materials"][material]["pbrMetallicRoughness"]["baseColorTexture"] = json!({"index": tex});
}

/// Sets material `material`'s alphaMode, alphaCutoff (when given) and baseColorFactor alpha.
pub fn set_alpha(json: &mut serde_json::Value, material: usize, mode: &str, cutoff: Option<f32>, factor: f32) {
    let m = &mut json["materials"][material];
    m["alphaMode"] = serde_json::json!(mode);
    if let Some(c) = cutoff {
        m["alphaCutoff"] = serde_json::json!(c);
    }
    m["pbrMetallicRoughness"]["baseColorFactor"][3] = serde_json::json!(factor);
}

/// An OpenEXR file as the contract compares images (SPEC section 8): every channel's samples as
/// bit patterns (so NaN equals NaN), by layer and channel name, and the `embrace.*` header
/// attributes less `embrace.command` and `embrace.seconds`, which differ from run to run.
#[derive(Debug, PartialEq)]
pub struct ExrImage {
    /// Size of the first layer.
    pub size: (usize, usize),
    /// "LAYER.CHANNEL" (or "CHANNEL") and its samples' bits, in the file's order.
    pub channels: Vec<(String, Vec<u32>)>,
    /// `embrace.*` name and value (as `embrace info` prints it), sorted, less command and seconds.
    pub attributes: Vec<(String, String)>,
}

/// Reads every channel of every layer of `path` and its comparable header attributes.
pub fn exr_image(path: &Path) -> ExrImage {
    use exr::prelude::{read_all_flat_layers_from_file, FlatSamples};
    let image = read_all_flat_layers_from_file(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let size = image.layer_data.first().map_or((0, 0), |l| (l.size.width(), l.size.height()));
    let mut channels = Vec::new();
    for layer in &image.layer_data {
        let prefix = layer.attributes.layer_name.as_ref().map(|n| format!("{n}.")).unwrap_or_default();
        for c in &layer.channel_data.list {
            let bits: Vec<u32> = match &c.sample_data {
                FlatSamples::F16(v) => v.iter().map(|x| u32::from(x.to_bits())).collect(),
                FlatSamples::F32(v) => v.iter().map(|x| x.to_bits()).collect(),
                FlatSamples::U32(v) => v.clone(),
            };
            channels.push((format!("{prefix}{}", c.name), bits));
        }
    }
    let header = embrace::film::metadata::read_header(path).unwrap_or_else(|e| panic!("{e}"));
    let attributes = header
        .metadata
        .sorted()
        .into_iter()
        .filter(|(n, _)| n != "embrace.command" && n != "embrace.seconds")
        .map(|(n, v)| (n, v.to_string()))
        .collect();
    ExrImage { size, channels, attributes }
}

/// Whether two EXR files hold the same image: [`exr_image`] equal.
pub fn same_image(a: &Path, b: &Path) -> bool {
    exr_image(a) == exr_image(b)
}

/// Panics, saying where, unless `a` and `b` hold the same image ([`same_image`]); `what` names the
/// comparison.
pub fn assert_same_image(a: &Path, b: &Path, what: &str) {
    let (x, y) = (exr_image(a), exr_image(b));
    let names = |i: &ExrImage| i.channels.iter().map(|c| c.0.clone()).collect::<Vec<_>>();
    assert_eq!((x.size, names(&x)), (y.size, names(&y)), "{what}: size or channels differ");
    for ((name, p), (_, q)) in x.channels.iter().zip(&y.channels) {
        let differ = p.iter().zip(q).filter(|(s, t)| s != t).count();
        assert!(differ == 0, "{what}: channel {name} differs in {differ} of {} samples", p.len());
    }
    assert_eq!(x.attributes, y.attributes, "{what}: header attributes differ");
}
