//! Writes the scenes of the speed-versus-accuracy figures in `docs/` (see `scripts/make-docs.sh`):
//! `cargo run --release --example docs_scenes -- OUT_DIR`.
//!
//! - `diffuse_sun.glb`: three diffuse spheres on a diffuse ground (for a small intense sun);
//! - `glossy.glb`: one glossy Phong sphere, n = 2000 (for a smooth map);
//! - `sphere_ground.glb`: a glossy and a matte sphere on a ground (for a real HDRI);
//! - `sun.hdr`: a generated sky with a 0.5°-radius sun, used when the shared quarry map is absent;
//! - `smooth.hdr`: a generated smooth sky, used when the shared blouberg map is absent;
//! - `plane_sun.glb` + `small_sun.hdr`: stability case 1 (a diffuse plane seen from above under
//!   a grey sky with a 2×2-texel sun of 5600: BRDF sampling fails);
//! - `mirror.glb` + `mirror_sky.hdr`: stability case 2 (a near-mirror Phong plane, n = 10⁴, under
//!   a smooth sky: environment sampling fails).
//!
//! The scenes name no environment: the script passes the maps with `--env`.

use std::path::PathBuf;

use embrace::scene::procedural::{
    ground, sphere_ground, uv_sphere, write_glb, write_latlong_hdr, MaterialData, SceneSpec,
};
use glam::Vec3;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = PathBuf::from(std::env::args().nth(1).ok_or("usage: docs_scenes OUT_DIR")?);
    std::fs::create_dir_all(&out)?;
    let camera = Some((Vec3::new(0.0, 1.3, 3.6), Vec3::new(0.0, 0.35, 0.0), 40.0));

    let diffuse = SceneSpec {
        meshes: vec![
            uv_sphere(Vec3::new(-0.7, 0.45, 0.0), 0.45, 32, 64, true, 0),
            uv_sphere(Vec3::new(0.35, 0.3, 0.45), 0.3, 32, 64, true, 1),
            uv_sphere(Vec3::new(0.6, 0.5, -0.6), 0.5, 32, 64, true, 0),
            ground(Vec3::ZERO, 30.0, 2),
        ],
        materials: vec![
            MaterialData::phong("white diffuse", [0.75; 3], [0.0; 3], 0.0),
            MaterialData::phong("red diffuse", [0.7, 0.2, 0.15], [0.0; 3], 0.0),
            MaterialData::phong("ground", [0.5; 3], [0.0; 3], 0.0),
        ],
        camera,
        environment: None,
    };
    write_glb(&diffuse, &out.join("diffuse_sun.glb"))?;

    let glossy = SceneSpec {
        meshes: vec![uv_sphere(Vec3::ZERO, 1.0, 64, 128, true, 0)],
        materials: vec![MaterialData::phong("glossy", [0.05, 0.04, 0.03], [0.9, 0.85, 0.8], 2000.0)],
        camera: Some((Vec3::new(0.0, 0.3, 3.4), Vec3::ZERO, 40.0)),
        environment: None,
    };
    write_glb(&glossy, &out.join("glossy.glb"))?;

    write_glb(&sphere_ground(), &out.join("sphere_ground.glb"))?;

    // A dim blue sky and a sun of 0.5° radius carrying most of the power, like quarry_01's.
    let sun = Vec3::new(0.4, 0.6, 0.7).normalize();
    write_latlong_hdr(&out.join("sun.hdr"), 2048, 1024, |d| {
        if d.dot(sun) > (0.5f32).to_radians().cos() {
            Vec3::new(30000.0, 28000.0, 25000.0)
        } else if d.y < 0.0 {
            Vec3::new(0.1, 0.09, 0.08)
        } else {
            Vec3::new(0.3, 0.45, 0.8) * (0.5 + 0.5 * d.y)
        }
    })?;
    // A smooth sky with no sun, the stand-in for blouberg_sunrise_2 when it is absent.
    write_latlong_hdr(&out.join("smooth.hdr"), 256, 128, |d| {
        let t = d.y.clamp(-1.0, 1.0) * 0.5 + 0.5;
        Vec3::new(1.2, 0.8, 0.5).lerp(Vec3::new(0.3, 0.5, 1.0), t) * (0.5 + d.x.abs())
    })?;
    // The stability suite's two failure cases (tests/stability.rs, docs/stability.md).
    let plane = |material: MaterialData, half: f32, eye: Vec3| SceneSpec {
        meshes: vec![ground(Vec3::ZERO, half, 0)],
        materials: vec![material],
        camera: Some((eye, Vec3::ZERO, 40.0)),
        environment: None,
    };
    let diffuse_plane = plane(MaterialData::phong("diffuse", [0.8; 3], [0.0; 3], 0.0), 1.5, Vec3::new(0.0, 2.0, 0.0));
    write_glb(&diffuse_plane, &out.join("plane_sun.glb"))?;
    let (w, h) = (256.0, 128.0);
    write_latlong_hdr(&out.join("small_sun.hdr"), 256, 128, |d| {
        // The texel of direction d (SPEC section 3): the 2×2 cluster at columns 64..66, rows 40..42.
        let phi = d.x.atan2(-d.z).rem_euclid(std::f32::consts::TAU);
        let (x, y) = (
            (phi / std::f32::consts::TAU * w).floor(),
            (d.y.clamp(-1.0, 1.0).acos() / std::f32::consts::PI * h).floor(),
        );
        if (64.0..66.0).contains(&x) && (40.0..42.0).contains(&y) {
            Vec3::splat(5600.0)
        } else {
            Vec3::splat(0.02)
        }
    })?;
    let mirror = plane(MaterialData::phong("mirror", [0.0; 3], [0.9; 3], 1e4), 20.0, Vec3::new(0.0, 1.0, 2.0));
    write_glb(&mirror, &out.join("mirror.glb"))?;
    write_latlong_hdr(&out.join("mirror_sky.hdr"), 64, 32, |d| {
        Vec3::new(0.6 + 0.3 * d.y, 0.7 + 0.2 * d.y + 0.1 * d.x, 0.9 + 0.1 * d.y - 0.1 * d.z).max(Vec3::splat(0.05))
    })?;
    println!(
        "wrote diffuse_sun.glb, glossy.glb, sphere_ground.glb, plane_sun.glb, mirror.glb, sun.hdr, smooth.hdr, small_sun.hdr and mirror_sky.hdr in {}",
        out.display()
    );
    Ok(())
}
