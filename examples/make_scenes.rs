//! Regenerates the bundled scenes in `scenes/`: `cargo run --example make_scenes`.

use std::path::Path;

use embrace::scene::procedural::{ground, uv_sphere, write_glb, write_latlong_hdr, MaterialData, SceneSpec};
use glam::Vec3;
use serde_json::json;

/// A clear sky: a blue gradient over a dim ground and a small sun of about 2.5° radius.
fn sky(d: Vec3) -> Vec3 {
    let sun = Vec3::new(0.55, 0.55, 0.63).normalize();
    if d.dot(sun) > 0.999 {
        return Vec3::new(420.0, 390.0, 340.0);
    }
    if d.y < 0.0 {
        return Vec3::new(0.12, 0.10, 0.08);
    }
    let t = d.y.sqrt();
    Vec3::new(0.9, 0.95, 1.0).lerp(Vec3::new(0.25, 0.45, 0.9), t)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    std::fs::create_dir_all(&dir)?;
    write_latlong_hdr(&dir.join("sky.hdr"), 512, 256, sky)?;

    let studio = SceneSpec {
        meshes: vec![
            uv_sphere(Vec3::new(-0.55, 0.5, 0.0), 0.5, 48, 96, true, 0),
            uv_sphere(Vec3::new(0.6, 0.35, 0.25), 0.35, 48, 96, true, 1),
            ground(Vec3::ZERO, 40.0, 2),
        ],
        materials: vec![
            MaterialData::phong("glossy copper", [0.35, 0.18, 0.08], [0.5, 0.4, 0.3], 300.0),
            MaterialData::phong("matte blue", [0.15, 0.3, 0.7], [0.0; 3], 0.0),
            MaterialData::phong("ground", [0.6, 0.6, 0.6], [0.0; 3], 0.0),
        ],
        camera: Some((Vec3::new(0.0, 1.2, 3.2), Vec3::new(0.0, 0.4, 0.0), 40.0)),
        environment: Some(json!({"uri": "sky.hdr", "mapping": "latlong", "scale": 1.0, "rotate_deg": 0.0})),
    };
    write_glb(&studio, &dir.join("studio.glb"))?;

    let furnace = SceneSpec {
        meshes: vec![uv_sphere(Vec3::ZERO, 1.0, 32, 64, false, 0)],
        materials: vec![MaterialData::phong("white diffuse", [0.8; 3], [0.0; 3], 0.0)],
        camera: None,
        environment: None,
    };
    write_glb(&furnace, &dir.join("furnace.glb"))?;
    println!("wrote scenes/studio.glb, scenes/furnace.glb, scenes/sky.hdr");
    Ok(())
}
