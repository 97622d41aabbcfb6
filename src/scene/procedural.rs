//! A small scene generator: spheres, quads and dense test meshes written as glTF binary (`.glb`).
//!
//! The bundled scenes in `scenes/` and the test scenes are made with it, so every test scene is
//! reproducible from code and nothing third-party is copied into the repository.

use std::path::Path;

use glam::{Mat3, Quat, Vec3};
use serde_json::{json, Value};

use crate::error::{Error, Result};
use crate::sampling::xorshift::XorShift64;

/// A triangle mesh to write: positions, optional normals, CCW triangles, material index.
#[derive(Clone, Debug, Default)]
pub struct MeshData {
    /// Vertex positions.
    pub positions: Vec<[f32; 3]>,
    /// Optional unit normals (one per vertex).
    pub normals: Option<Vec<[f32; 3]>>,
    /// Triangle indices, three per face, counter-clockwise seen from outside.
    pub indices: Vec<u32>,
    /// Index into [`SceneSpec::materials`].
    pub material: usize,
    /// Optional `TEXCOORD_0`, one per vertex.
    pub uvs: Option<Vec<[f32; 2]>>,
    /// Optional `TEXCOORD_1`.
    pub uvs1: Option<Vec<[f32; 2]>>,
    /// Optional `TANGENT` (xyz, w = bitangent sign).
    pub tangents: Option<Vec<[f32; 4]>>,
}

/// A texture to embed as a PNG: 8-bit RGBA pixels, row 0 at the top (glTF v = 0).
#[derive(Clone, Debug)]
pub struct TextureData {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// `width·height·4` bytes.
    pub rgba: Vec<u8>,
    /// Sampler magFilter/minFilter NEAREST (else LINEAR).
    pub nearest: bool,
    /// The `texCoord` of the texture reference.
    pub tex_coord: u32,
    /// A `KHR_texture_transform` object for the reference.
    pub transform: Option<Value>,
}

impl TextureData {
    /// `width`×`height` texels from RGBA bytes.
    pub fn new(width: u32, height: u32, rgba: Vec<u8>) -> Self {
        TextureData { width, height, rgba, nearest: false, tex_coord: 0, transform: None }
    }

    /// A 1×1 texture of one RGBA code.
    pub fn solid(rgba: [u8; 4]) -> Self {
        TextureData::new(1, 1, rgba.to_vec())
    }
}

/// A material's textures, emission and normal map (all optional).
#[derive(Clone, Debug, Default)]
pub struct Maps {
    /// `baseColorTexture`.
    pub base_color: Option<TextureData>,
    /// `metallicRoughnessTexture`.
    pub metallic_roughness: Option<TextureData>,
    /// `normalTexture` and its scale.
    pub normal: Option<(TextureData, f32)>,
    /// `emissiveTexture`.
    pub emissive: Option<TextureData>,
    /// `occlusionTexture`.
    pub occlusion: Option<TextureData>,
    /// `emissiveFactor`.
    pub emissive_factor: [f32; 3],
    /// `KHR_materials_emissive_strength`.
    pub emissive_strength: Option<f32>,
}

/// A material to write: plain pbrMetallicRoughness, or `extras.phong` when `phong` is set.
#[derive(Clone, Debug)]
pub struct MaterialData {
    /// Name.
    pub name: String,
    /// pbrMetallicRoughness base colour (RGB).
    pub base_color: [f32; 3],
    /// Metallic factor.
    pub metallic: f32,
    /// Roughness factor.
    pub roughness: f32,
    /// `(diffuse, specular, exponent)` written as `extras.phong`.
    pub phong: Option<([f32; 3], [f32; 3], f32)>,
    /// Textures and emission.
    pub maps: Maps,
}

impl MaterialData {
    /// A Phong material given directly (SPEC section 4 `extras.phong`).
    pub fn phong(name: &str, diffuse: [f32; 3], specular: [f32; 3], exponent: f32) -> Self {
        MaterialData {
            name: name.into(),
            base_color: diffuse,
            metallic: 0.0,
            roughness: 1.0,
            phong: Some((diffuse, specular, exponent)),
            maps: Maps::default(),
        }
    }

    /// A pbrMetallicRoughness material with these factors.
    pub fn pbr(name: &str, base_color: [f32; 3], metallic: f32, roughness: f32) -> Self {
        MaterialData { name: name.into(), base_color, metallic, roughness, phong: None, maps: Maps::default() }
    }
}

/// A whole scene to write.
#[derive(Clone, Debug, Default)]
pub struct SceneSpec {
    /// Meshes (each becomes one node with one primitive).
    pub meshes: Vec<MeshData>,
    /// Materials.
    pub materials: Vec<MaterialData>,
    /// Optional camera: eye, target, vertical field of view in degrees.
    pub camera: Option<(Vec3, Vec3, f32)>,
    /// Optional root `extras.environment` object.
    pub environment: Option<Value>,
}

/// What kind of `KHR_lights_punctual` light to write.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightKind {
    /// A point light.
    Point,
    /// A spot light; a cone angle left `None` is omitted, so the glTF default applies (inner 0,
    /// outer π/4).
    Spot {
        /// `innerConeAngle`, radians.
        inner: Option<f32>,
        /// `outerConeAngle`, radians.
        outer: Option<f32>,
    },
    /// A directional light.
    Directional,
}

/// A `KHR_lights_punctual` light on its own node (translation, then rotation: the light shines
/// along the rotated −Z). Values are written as given, so that tests can write bad ones.
#[derive(Clone, Debug, PartialEq)]
pub struct LightData {
    /// The light's `name`.
    pub name: String,
    /// Point, spot or directional.
    pub kind: LightKind,
    /// `color` (linear RGB).
    pub color: [f32; 3],
    /// `intensity` (embrace: W/sr for point and spot, W/m² for directional).
    pub intensity: f32,
    /// `range`, written when set (embrace ignores it).
    pub range: Option<f32>,
    /// The node's translation.
    pub translation: Vec3,
    /// The node's rotation.
    pub rotation: Quat,
}

impl LightData {
    /// A point light at `position`.
    pub fn point(name: &str, position: Vec3, color: [f32; 3], intensity: f32) -> Self {
        LightData {
            name: name.into(),
            kind: LightKind::Point,
            color,
            intensity,
            range: None,
            translation: position,
            rotation: Quat::IDENTITY,
        }
    }

    /// A spot light at `position` shining along `direction`, with cone angles in radians.
    pub fn spot(
        name: &str,
        position: Vec3,
        direction: Vec3,
        inner: f32,
        outer: f32,
        color: [f32; 3],
        intensity: f32,
    ) -> Self {
        LightData {
            kind: LightKind::Spot { inner: Some(inner), outer: Some(outer) },
            ..LightData::point(name, position, color, intensity).aimed(direction)
        }
    }

    /// A directional light whose light travels along `direction`.
    pub fn directional(name: &str, direction: Vec3, color: [f32; 3], intensity: f32) -> Self {
        LightData {
            kind: LightKind::Directional,
            ..LightData::point(name, Vec3::ZERO, color, intensity).aimed(direction)
        }
    }

    /// This light with its node rotated so that its −Z points along `direction`.
    pub fn aimed(self, direction: Vec3) -> Self {
        LightData { rotation: look_at_rotation(Vec3::ZERO, direction), ..self }
    }

    /// The light's JSON object (for the root's `KHR_lights_punctual.lights`).
    pub fn json(&self) -> Value {
        let mut v = json!({"name": self.name, "color": self.color, "intensity": self.intensity});
        match self.kind {
            LightKind::Point => v["type"] = json!("point"),
            LightKind::Directional => v["type"] = json!("directional"),
            LightKind::Spot { inner, outer } => {
                v["type"] = json!("spot");
                let mut spot = json!({});
                if let Some(a) = inner {
                    spot["innerConeAngle"] = json!(a);
                }
                if let Some(a) = outer {
                    spot["outerConeAngle"] = json!(a);
                }
                v["spot"] = spot;
            }
        }
        if let Some(r) = self.range {
            v["range"] = json!(r);
        }
        v
    }
}

/// Adds `lights` to glTF JSON made by [`to_gltf`]: the root's `KHR_lights_punctual.lights`, one
/// node per light in the default scene, and the extension in `extensionsUsed`.
pub fn add_lights(root: &mut Value, lights: &[LightData]) {
    if lights.is_empty() {
        return;
    }
    root["extensions"]["KHR_lights_punctual"] =
        json!({"lights": lights.iter().map(LightData::json).collect::<Vec<_>>()});
    for (i, l) in lights.iter().enumerate() {
        let node = json!({"name": format!("light node {i}"), "translation": l.translation.to_array(),
            "rotation": l.rotation.to_array(), "extensions": {"KHR_lights_punctual": {"light": i}}});
        if let Some(nodes) = root["nodes"].as_array_mut() {
            nodes.push(node);
            let index = nodes.len() - 1;
            if let Some(scene) = root["scenes"][0]["nodes"].as_array_mut() {
                scene.push(json!(index));
            }
        }
    }
    let mut used: Vec<Value> = root["extensionsUsed"].as_array().cloned().unwrap_or_default();
    used.push(json!("KHR_lights_punctual"));
    root["extensionsUsed"] = Value::Array(used);
}

/// Writes `spec` with `lights` as a `.glb` file.
pub fn write_lit_glb(spec: &SceneSpec, lights: &[LightData], path: &Path) -> Result<()> {
    let (mut json, bin) = to_gltf(spec);
    add_lights(&mut json, lights);
    std::fs::write(path, glb_bytes(&json, &bin)).map_err(|e| Error::file(path, format!("cannot write: {e}")))
}

/// A quad of side `2·half` centred at `center` in the plane y = center.y, facing −Y (down): an
/// emitter for a ceiling when its material emits.
pub fn ceiling(center: Vec3, half: f32, material: usize) -> MeshData {
    let g = ground(center, half, material);
    MeshData { normals: Some(vec![[0.0, -1.0, 0.0]; 4]), indices: vec![0, 2, 1, 0, 3, 2], ..g }
}

/// A UV sphere with `rings` latitude bands and `segments` longitude sectors (outward normals).
pub fn uv_sphere(
    center: Vec3,
    radius: f32,
    rings: u32,
    segments: u32,
    with_normals: bool,
    material: usize,
) -> MeshData {
    let mut positions = Vec::new();
    let mut normals = Vec::new();
    for r in 0..=rings {
        let theta = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..=segments {
            let phi = 2.0 * std::f32::consts::PI * s as f32 / segments as f32;
            let n = Vec3::new(theta.sin() * phi.cos(), theta.cos(), -theta.sin() * phi.sin());
            positions.push((center + n * radius).to_array());
            normals.push(n.to_array());
        }
    }
    let mut indices = Vec::new();
    let row = segments + 1;
    for r in 0..rings {
        for s in 0..segments {
            let a = r * row + s;
            let b = a + row;
            // Skip the degenerate halves of the pole quads.
            if r != 0 {
                indices.extend([a, b, a + 1]);
            }
            if r != rings - 1 {
                indices.extend([a + 1, b, b + 1]);
            }
        }
    }
    MeshData { positions, normals: with_normals.then_some(normals), indices, material, ..Default::default() }
}

/// A square of side `2·half` in the plane y = `height`, facing +Y.
pub fn ground(center: Vec3, half: f32, material: usize) -> MeshData {
    let c = center;
    let positions = vec![
        [c.x - half, c.y, c.z - half],
        [c.x - half, c.y, c.z + half],
        [c.x + half, c.y, c.z + half],
        [c.x + half, c.y, c.z - half],
    ];
    MeshData {
        positions,
        normals: Some(vec![[0.0, 1.0, 0.0]; 4]),
        indices: vec![0, 1, 2, 0, 2, 3],
        material,
        ..Default::default()
    }
}

/// [`ground`] with `TEXCOORD_0`: u along +X, v along +Z, (0, 0) at the −X −Z corner.
pub fn textured_ground(center: Vec3, half: f32, material: usize) -> MeshData {
    MeshData { uvs: Some(vec![[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]]), ..ground(center, half, material) }
}

/// A dense mesh with depth complexity: `count` spheres of `rings`·`segments`·2 triangles each,
/// placed deterministically in a cube of side 2 so that they overlap.
pub fn sphere_cloud(count: u32, rings: u32, segments: u32, material: usize) -> MeshData {
    let mut out = MeshData { material, normals: Some(Vec::new()), ..Default::default() };
    let mut rng = XorShift64::new(0x9E37_79B9_7F4A_7C15);
    let mut next = || rng.next_f32();
    for _ in 0..count {
        let c = Vec3::new(next() * 2.0 - 1.0, next() * 2.0 - 1.0, next() * 2.0 - 1.0);
        let s = uv_sphere(c, 0.1 + 0.2 * next(), rings, segments, true, material);
        let base = out.positions.len() as u32;
        out.positions.extend(s.positions);
        if let (Some(n), Some(sn)) = (out.normals.as_mut(), s.normals) {
            n.extend(sn);
        }
        out.indices.extend(s.indices.iter().map(|i| i + base));
    }
    out
}

fn look_at_rotation(eye: Vec3, target: Vec3) -> Quat {
    let f = (target - eye).normalize();
    let up = if f.y.abs() > 0.999 { Vec3::Z } else { Vec3::Y };
    let r = f.cross(up).normalize();
    let u = r.cross(f);
    Quat::from_mat3(&Mat3::from_cols(r, u, -f)).normalize()
}

/// The docs' `sphere_ground` scene: a glossy copper sphere (n = 200) and a matte blue one on a
/// grey ground, seen from above the ground (`scripts/make-docs.sh`, `scripts/compare-auto.sh`
/// and `tests/auto.rs` render this one spec).
pub fn sphere_ground() -> SceneSpec {
    SceneSpec {
        meshes: vec![
            uv_sphere(Vec3::new(-0.5, 0.5, 0.0), 0.5, 48, 96, true, 0),
            uv_sphere(Vec3::new(0.6, 0.35, 0.3), 0.35, 48, 96, true, 1),
            ground(Vec3::ZERO, 30.0, 2),
        ],
        materials: vec![
            MaterialData::phong("glossy copper", [0.3, 0.15, 0.07], [0.5, 0.4, 0.3], 200.0),
            MaterialData::phong("matte blue", [0.15, 0.3, 0.7], [0.0; 3], 0.0),
            MaterialData::phong("ground", [0.6; 3], [0.0; 3], 0.0),
        ],
        camera: Some((Vec3::new(0.0, 1.3, 3.6), Vec3::new(0.0, 0.35, 0.0), 40.0)),
        environment: None,
    }
}

/// Builds the glTF JSON and the binary buffer for `spec`.
pub fn to_gltf(spec: &SceneSpec) -> (Value, Vec<u8>) {
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let mut meshes = Vec::new();
    let mut nodes = Vec::new();
    let mut push_view = |bin: &mut Vec<u8>, bytes: &[u8], target: u32| {
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        let off = bin.len();
        bin.extend_from_slice(bytes);
        let mut view = json!({"buffer": 0, "byteOffset": off, "byteLength": bytes.len()});
        // 0: an image's view, which has no target.
        if target != 0 {
            view["target"] = json!(target);
        }
        views.push(view);
        views.len() - 1
    };
    for (i, m) in spec.meshes.iter().enumerate() {
        let pos: Vec<u8> = m.positions.iter().flatten().flat_map(|f| f.to_le_bytes()).collect();
        let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        for p in &m.positions {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let v = push_view(&mut bin, &pos, 34962);
        accessors.push(json!({"bufferView": v, "componentType": 5126, "count": m.positions.len(), "type": "VEC3", "min": lo, "max": hi}));
        let mut attributes = json!({"POSITION": accessors.len() - 1});
        if let Some(n) = &m.normals {
            let nb: Vec<u8> = n.iter().flatten().flat_map(|f| f.to_le_bytes()).collect();
            let v = push_view(&mut bin, &nb, 34962);
            accessors.push(json!({"bufferView": v, "componentType": 5126, "count": n.len(), "type": "VEC3"}));
            attributes["NORMAL"] = json!(accessors.len() - 1);
        }
        for (name, set) in [("TEXCOORD_0", &m.uvs), ("TEXCOORD_1", &m.uvs1)] {
            if let Some(t) = set {
                let b: Vec<u8> = t.iter().flatten().flat_map(|f| f.to_le_bytes()).collect();
                let v = push_view(&mut bin, &b, 34962);
                accessors.push(json!({"bufferView": v, "componentType": 5126, "count": t.len(), "type": "VEC2"}));
                attributes[name] = json!(accessors.len() - 1);
            }
        }
        if let Some(t) = &m.tangents {
            let b: Vec<u8> = t.iter().flatten().flat_map(|f| f.to_le_bytes()).collect();
            let v = push_view(&mut bin, &b, 34962);
            accessors.push(json!({"bufferView": v, "componentType": 5126, "count": t.len(), "type": "VEC4"}));
            attributes["TANGENT"] = json!(accessors.len() - 1);
        }
        let ib: Vec<u8> = m.indices.iter().flat_map(|i| i.to_le_bytes()).collect();
        let v = push_view(&mut bin, &ib, 34963);
        accessors.push(json!({"bufferView": v, "componentType": 5125, "count": m.indices.len(), "type": "SCALAR"}));
        meshes.push(json!({"name": format!("mesh{i}"), "primitives": [{"attributes": attributes, "indices": accessors.len() - 1, "material": m.material, "mode": 4}]}));
        nodes.push(json!({"name": format!("mesh{i}"), "mesh": i}));
    }
    let mut images = Vec::new();
    let mut samplers = Vec::new();
    let mut textures = Vec::new();
    let mut used = Vec::new();
    let mut texture_ref = |bin: &mut Vec<u8>, t: &TextureData, used: &mut Vec<&str>| {
        let mut png = Vec::new();
        let encoded = image::RgbaImage::from_raw(t.width, t.height, t.rgba.clone())
            .map(|img| img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png));
        assert!(
            matches!(encoded, Some(Ok(()))),
            "texture {}×{} needs {} RGBA bytes",
            t.width,
            t.height,
            t.width * t.height * 4
        );
        let v = push_view(bin, &png, 0);
        images.push(json!({"bufferView": v, "mimeType": "image/png"}));
        let filter = if t.nearest { 9728 } else { 9729 };
        samplers.push(json!({"magFilter": filter, "minFilter": filter}));
        textures.push(json!({"source": images.len() - 1, "sampler": samplers.len() - 1}));
        let mut r = json!({"index": textures.len() - 1, "texCoord": t.tex_coord});
        if let Some(x) = &t.transform {
            r["extensions"] = json!({"KHR_texture_transform": x});
            used.push("KHR_texture_transform");
        }
        r
    };
    let mut materials = Vec::new();
    for m in &spec.materials {
        let mut v = json!({
            "name": m.name,
            "pbrMetallicRoughness": {"baseColorFactor": [m.base_color[0], m.base_color[1], m.base_color[2], 1.0],
                "metallicFactor": m.metallic, "roughnessFactor": m.roughness}
        });
        if let Some((d, s, n)) = m.phong {
            v["extras"] = json!({"phong": {"diffuse": d, "specular": s, "exponent": n}});
        }
        let x = &m.maps;
        if let Some(t) = &x.base_color {
            v["pbrMetallicRoughness"]["baseColorTexture"] = texture_ref(&mut bin, t, &mut used);
        }
        if let Some(t) = &x.metallic_roughness {
            v["pbrMetallicRoughness"]["metallicRoughnessTexture"] = texture_ref(&mut bin, t, &mut used);
        }
        if let Some((t, scale)) = &x.normal {
            v["normalTexture"] = texture_ref(&mut bin, t, &mut used);
            v["normalTexture"]["scale"] = json!(scale);
        }
        if let Some(t) = &x.emissive {
            v["emissiveTexture"] = texture_ref(&mut bin, t, &mut used);
        }
        if let Some(t) = &x.occlusion {
            v["occlusionTexture"] = texture_ref(&mut bin, t, &mut used);
        }
        if x.emissive_factor != [0.0; 3] {
            v["emissiveFactor"] = json!(x.emissive_factor);
        }
        if let Some(s) = x.emissive_strength {
            v["extensions"] = json!({"KHR_materials_emissive_strength": {"emissiveStrength": s}});
            used.push("KHR_materials_emissive_strength");
        }
        materials.push(v);
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let mut root = json!({
        "asset": {"version": "2.0", "generator": "embrace scene generator"},
        "scene": 0,
        "buffers": [{"byteLength": bin.len()}],
        "bufferViews": views,
        "accessors": accessors,
        "materials": materials,
        "meshes": meshes,
    });
    if !images.is_empty() {
        root["images"] = Value::Array(images);
        root["samplers"] = Value::Array(samplers);
        root["textures"] = Value::Array(textures);
    }
    used.sort_unstable();
    used.dedup();
    if !used.is_empty() {
        root["extensionsUsed"] = json!(used);
    }
    if let Some((eye, target, yfov)) = spec.camera {
        let q = look_at_rotation(eye, target);
        nodes.push(json!({"name": "camera", "camera": 0, "translation": eye.to_array(), "rotation": q.to_array()}));
        root["cameras"] = json!([{"type": "perspective", "perspective": {"yfov": yfov.to_radians(), "znear": 0.01}}]);
    }
    root["scenes"] = json!([{"nodes": (0..nodes.len()).collect::<Vec<_>>()}]);
    root["nodes"] = Value::Array(nodes);
    if let Some(env) = &spec.environment {
        root["extras"] = json!({"environment": env});
    }
    (root, bin)
}

/// Packs glTF JSON and a binary buffer as a `.glb` byte string.
pub fn glb_bytes(json: &Value, bin: &[u8]) -> Vec<u8> {
    let mut text = json.to_string().into_bytes();
    while !text.len().is_multiple_of(4) {
        text.push(b' ');
    }
    let total = 12 + 8 + text.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend(b"glTF");
    out.extend(2u32.to_le_bytes());
    out.extend((total as u32).to_le_bytes());
    out.extend((text.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(&text);
    out.extend((bin.len() as u32).to_le_bytes());
    out.extend(b"BIN\0");
    out.extend(bin);
    out
}

/// Writes `spec` as a `.glb` file.
pub fn write_glb(spec: &SceneSpec, path: &Path) -> Result<()> {
    let (json, bin) = to_gltf(spec);
    std::fs::write(path, glb_bytes(&json, &bin)).map_err(|e| Error::file(path, format!("cannot write: {e}")))
}

/// Writes a lat-long Radiance `.hdr` map of `width`×`height` texels from `f(direction)`.
pub fn write_latlong_hdr(path: &Path, width: u32, height: u32, f: impl Fn(Vec3) -> Vec3) -> Result<()> {
    let mut px = Vec::with_capacity((width * height) as usize);
    for y in 0..height {
        for x in 0..width {
            // SPEC section 3: φ = 2πu, θ = πv, d = (sin φ sin θ, cos θ, −cos φ sin θ).
            let phi = 2.0 * std::f32::consts::PI * (x as f32 + 0.5) / width as f32;
            let theta = std::f32::consts::PI * (y as f32 + 0.5) / height as f32;
            let d = Vec3::new(phi.sin() * theta.sin(), theta.cos(), -phi.cos() * theta.sin());
            let c = f(d);
            px.push(image::Rgb([c.x, c.y, c.z]));
        }
    }
    let file = std::fs::File::create(path).map_err(|e| Error::file(path, format!("cannot write: {e}")))?;
    image::codecs::hdr::HdrEncoder::new(std::io::BufWriter::new(file))
        .encode(&px, width as usize, height as usize)
        .map_err(|e| Error::file(path, format!("cannot write: {e}")))
}
