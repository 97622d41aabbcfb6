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
