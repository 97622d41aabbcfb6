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
        }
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
    MeshData { positions, normals: with_normals.then_some(normals), indices, material }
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
    MeshData { positions, normals: Some(vec![[0.0, 1.0, 0.0]; 4]), indices: vec![0, 1, 2, 0, 2, 3], material }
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
        views.push(json!({"buffer": 0, "byteOffset": off, "byteLength": bytes.len(), "target": target}));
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
        let ib: Vec<u8> = m.indices.iter().flat_map(|i| i.to_le_bytes()).collect();
        let v = push_view(&mut bin, &ib, 34963);
        accessors.push(json!({"bufferView": v, "componentType": 5125, "count": m.indices.len(), "type": "SCALAR"}));
        meshes.push(json!({"name": format!("mesh{i}"), "primitives": [{"attributes": attributes, "indices": accessors.len() - 1, "material": m.material, "mode": 4}]}));
        nodes.push(json!({"name": format!("mesh{i}"), "mesh": i}));
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let materials: Vec<Value> = spec
        .materials
        .iter()
        .map(|m| {
            let mut v = json!({
                "name": m.name,
                "pbrMetallicRoughness": {"baseColorFactor": [m.base_color[0], m.base_color[1], m.base_color[2], 1.0],
                    "metallicFactor": m.metallic, "roughnessFactor": m.roughness}
            });
            if let Some((d, s, n)) = m.phong {
                v["extras"] = json!({"phong": {"diffuse": d, "specular": s, "exponent": n}});
            }
            v
        })
        .collect();
    let mut root = json!({
        "asset": {"version": "2.0", "generator": "embrace scene generator"},
        "scene": 0,
        "buffers": [{"byteLength": bin.len()}],
        "bufferViews": views,
        "accessors": accessors,
        "materials": materials,
        "meshes": meshes,
    });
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
