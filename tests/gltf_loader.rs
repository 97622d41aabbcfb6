//! glTF loading: `.gltf` with `data:` and external buffers, `.glb`; u8/u16/u32 indices or none;
//! node hierarchies with matrix or TRS; normals transformed; mirrored nodes keep outward faces;
//! cameras; materials per SPEC section 4; unsupported required extensions refused.

use std::path::Path;

use embrace::scene::Scene;
use glam::Vec3;
use serde_json::{json, Value};

/// One triangle (0,0,0), (1,0,0), (0,1,0) facing +Z, with +Z normals, indices as `index_type`.
fn triangle_gltf(index_type: Option<u32>, nodes: Value, external: Option<&str>) -> (Value, Vec<u8>) {
    let mut bin = Vec::new();
    for p in [[0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] {
        for c in p {
            bin.extend(c.to_le_bytes());
        }
    }
    for _ in 0..3 {
        for c in [0f32, 0.0, 1.0] {
            bin.extend(c.to_le_bytes());
        }
    }
    let idx_off = bin.len();
    let mut accessors = vec![
        json!({"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0,0,0], "max": [1,1,0]}),
        json!({"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3"}),
    ];
    let mut views = vec![
        json!({"buffer": 0, "byteOffset": 0, "byteLength": 36}),
        json!({"buffer": 0, "byteOffset": 36, "byteLength": 36}),
    ];
    let mut prim = json!({"attributes": {"POSITION": 0, "NORMAL": 1}, "material": 0});
    if let Some(ct) = index_type {
        let size = match ct {
            5121 => 1,
            5123 => 2,
            _ => 4,
        };
        for i in 0u32..3 {
            bin.extend(&i.to_le_bytes()[..size]);
        }
        while bin.len() % 4 != 0 {
            bin.push(0);
        }
        views.push(json!({"buffer": 0, "byteOffset": idx_off, "byteLength": 3 * size}));
        accessors.push(json!({"bufferView": 2, "componentType": ct, "count": 3, "type": "SCALAR"}));
        prim["indices"] = json!(2);
    }
    let uri = match external {
        Some(name) => name.to_string(),
        None => format!("data:application/octet-stream;base64,{}", base64::encode(&bin)),
    };
    let doc = json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": nodes,
        "meshes": [{"primitives": [prim]}],
        "materials": [{"name": "m", "pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.5, 0.5, 1], "metallicFactor": 0, "roughnessFactor": 1}}],
        "buffers": [{"byteLength": bin.len(), "uri": uri}],
        "bufferViews": views,
        "accessors": accessors,
    });
    (doc, bin)
}

fn write(dir: &Path, name: &str, doc: &Value) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, doc.to_string()).expect("write");
    p
}

fn close(a: Vec3, b: Vec3) -> bool {
    (a - b).length() < 1e-5
}

#[test]
fn index_types_and_no_indices_all_load() {
    let dir = tempfile::tempdir().expect("tempdir");
    for ct in [Some(5121), Some(5123), Some(5125), None] {
        let (doc, _) = triangle_gltf(ct, json!([{"mesh": 0}]), None);
        let scene = Scene::load(&write(dir.path(), "t.gltf", &doc)).expect("load");
        assert_eq!(scene.triangle_count(), 1, "{ct:?}");
        assert_eq!(scene.meshes[0].indices[0], [0, 1, 2], "{ct:?}");
        // Only what the material needs: no texture, so no UVs.
        assert!(scene.meshes[0].uvs.is_none());
    }
}

#[test]
fn external_buffer_and_glb_load_the_same_scene() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (doc, bin) = triangle_gltf(Some(5125), json!([{"mesh": 0}]), Some("tri.bin"));
    std::fs::write(dir.path().join("tri.bin"), &bin).expect("write bin");
    let a = Scene::load(&write(dir.path(), "ext.gltf", &doc)).expect("external");
    let mut glb_doc = doc.clone();
    glb_doc["buffers"] = json!([{"byteLength": bin.len()}]);
    let glb = embrace::scene::procedural::glb_bytes(&glb_doc, &bin);
    std::fs::write(dir.path().join("t.glb"), glb).expect("write glb");
    let b = Scene::load(&dir.path().join("t.glb")).expect("glb");
    assert_eq!(a.meshes[0].positions, b.meshes[0].positions);
    assert_eq!(a.meshes[0].indices, b.meshes[0].indices);
}

#[test]
fn node_hierarchy_with_trs_and_matrix() {
    let dir = tempfile::tempdir().expect("tempdir");
    // Parent: translate (10,0,0) and scale 2 by TRS; child: rotate 90° about +Y by a matrix.
    let nodes = json!([
        {"translation": [10, 0, 0], "scale": [2, 2, 2], "children": [1]},
        {"matrix": [0,0,-1,0, 0,1,0,0, 1,0,0,0, 0,0,0,1], "mesh": 0}
    ]);
    let (doc, _) = triangle_gltf(None, nodes, None);
    let scene = Scene::load(&write(dir.path(), "h.gltf", &doc)).expect("load");
    let m = &scene.meshes[0];
    // Column-major matrix: x → (0,0,−1), z → (1,0,0). Vertex (1,0,0) → (0,0,−1) → ×2 + (10,0,0).
    assert!(close(m.positions[1], Vec3::new(10.0, 0.0, -2.0)), "{:?}", m.positions[1]);
    assert!(close(m.positions[2], Vec3::new(10.0, 2.0, 0.0)), "{:?}", m.positions[2]);
    let n = m.normals.as_ref().expect("normals")[0];
    assert!(close(n, Vec3::X), "normal {n:?}");
    // The geometric normal of the transformed triangle agrees with the shading normal.
    let [a, b, c] = m.triangle(0);
    assert!((b - a).cross(c - a).normalize().dot(n) > 0.999);
}

#[test]
fn mirroring_node_keeps_faces_outward() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (doc, _) = triangle_gltf(None, json!([{"scale": [1, 1, -1], "mesh": 0}]), None);
    let scene = Scene::load(&write(dir.path(), "m.gltf", &doc)).expect("load");
    let m = &scene.meshes[0];
    let n = m.normals.as_ref().expect("normals")[0];
    assert!(close(n, Vec3::NEG_Z), "{n:?}");
    let [a, b, c] = m.triangle(0);
    assert!((b - a).cross(c - a).normalize().dot(n) > 0.999, "winding not flipped");
}

#[test]
fn camera_node_and_materials() {
    let dir = tempfile::tempdir().expect("tempdir");
    let nodes = json!([{"mesh": 0}, {"camera": 0, "translation": [0, 0, 5]}]);
    let (mut doc, _) = triangle_gltf(None, nodes, None);
    doc["scenes"] = json!([{"nodes": [0, 1]}]);
    doc["cameras"] = json!([{"type": "perspective", "perspective": {"yfov": 0.5, "znear": 0.1}}]);
    doc["materials"][0]["extras"] =
        json!({"phong": {"diffuse": [0.2, 0.3, 0.4], "specular": [0.1, 0.1, 0.1], "exponent": 50}});
    let scene = Scene::load(&write(dir.path(), "c.gltf", &doc)).expect("load");
    let (_, cam) = &scene.cameras[0];
    assert!(close(cam.position, Vec3::new(0.0, 0.0, 5.0)));
    assert!(close(cam.forward, Vec3::NEG_Z));
    assert!((cam.yfov - 0.5).abs() < 1e-6);
    let m = &scene.materials[0];
    assert_eq!(m.rho_d, Vec3::new(0.2, 0.3, 0.4), "extras.phong wins over pbrMetallicRoughness");
    assert_eq!(m.exponent, 50.0);
}

#[test]
fn metallic_roughness_mapping_and_default_material() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (mut doc, _) = triangle_gltf(None, json!([{"mesh": 0}]), None);
    doc["materials"][0]["pbrMetallicRoughness"] =
        json!({"baseColorFactor": [0.5, 0.25, 0.8, 1], "metallicFactor": 0.5, "roughnessFactor": 0.5});
    let scene = Scene::load(&write(dir.path(), "mr.gltf", &doc)).expect("load");
    let m = &scene.materials[0];
    // ρd = c(1 − m)(1 − ρs): the diffuse lobe gets what the specular one does not reflect.
    assert!(close(m.rho_d, Vec3::new(0.25 * 0.73, 0.125 * 0.855, 0.4 * 0.58)), "{:?}", m.rho_d);
    assert!(close(m.rho_s, Vec3::new(0.27, 0.145, 0.42)), "{:?}", m.rho_s);
    assert!((m.exponent - 30.0).abs() < 1e-3, "n = 2/α² − 2 with α = 0.25: {}", m.exponent);

    doc["meshes"][0]["primitives"][0].as_object_mut().expect("object").remove("material");
    let scene = Scene::load(&write(dir.path(), "def.gltf", &doc)).expect("load");
    let d = &scene.materials[scene.meshes[0].material as usize];
    assert_eq!((d.rho_d, d.rho_s, d.exponent), (Vec3::ZERO, Vec3::ONE, 0.0), "glTF default material");
}

#[test]
fn unsupported_required_extension_is_named() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (mut doc, _) = triangle_gltf(None, json!([{"mesh": 0}]), None);
    doc["extensionsUsed"] = json!(["KHR_draco_mesh_compression"]);
    doc["extensionsRequired"] = json!(["KHR_draco_mesh_compression"]);
    let err = Scene::load(&write(dir.path(), "x.gltf", &doc)).expect_err("must refuse");
    assert_eq!(err.exit_code(), 2);
    assert!(err.to_string().contains("KHR_draco_mesh_compression"), "{err}");
}

#[test]
fn shared_assets_load_when_present() {
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/assets/models");
    if !base.exists() {
        eprintln!("skipped: {} is absent", base.display());
        return;
    }
    for (f, tris) in [
        ("Box/Box.gltf", 12),
        ("bunny_3k.glb", 3674),
        ("cornell_box.glb", 32),
        ("Duck.glb", 4212),
        ("Suzanne/Suzanne.gltf", 3936),
        ("DamagedHelmet.glb", 15452),
        // 121 496 in the file, 11 160 of them of zero area (dropped, with a warning).
        ("2CylinderEngine/2CylinderEngine.gltf", 110_336),
        ("lucy_100k.glb", 100_000),
    ] {
        let s = Scene::load(&base.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert_eq!(s.triangle_count(), tris, "{f}");
    }
    let engine = Scene::load(&base.join("2CylinderEngine/2CylinderEngine.gltf")).expect("engine");
    assert_eq!(engine.warnings, ["dropped 11160 zero-area triangle(s), which can never be hit"]);
    let bunny = Scene::load(&base.join("bunny_3k.glb")).expect("bunny");
    assert!(bunny.meshes[0].normals.is_none(), "bunny_3k has no NORMAL: geometric normals are used");
}
