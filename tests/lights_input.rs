//! The lights a scene brings, as they are read: `KHR_lights_punctual` placed by node transforms in
//! the SPEC's units, bad lights refused as input errors, `--light-scale`, the black default
//! environment of a lit scene, and `info`'s listing (SPEC sections 3, 4 Lights and 6).

mod common;

use std::f32::consts::{FRAC_PI_2, FRAC_PI_4};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use embrace::integrator::Budget;
use embrace::job::{EnvironmentOptions, ImageOptions, RenderJob, RenderOptions};
use embrace::scene::procedural::{
    add_lights, ceiling, glb_bytes, ground, to_gltf, write_glb, write_lit_glb, LightData, LightKind, MaterialData,
    SceneSpec,
};
use embrace::scene::{Punctual, Scene};
use glam::Vec3;
use serde_json::{json, Value};

fn run(args: &[&str], cwd: &Path) -> Output {
    Command::new(common::bin()).args(args).current_dir(cwd).output().expect("run embrace")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A grey ground quad seen from above and to the side, its upper half sky.
fn ground_spec() -> SceneSpec {
    SceneSpec {
        meshes: vec![ground(Vec3::ZERO, 1.0, 0)],
        materials: vec![MaterialData::phong("grey", [0.5; 3], [0.0; 3], 0.0)],
        camera: Some((Vec3::new(0.0, 0.5, 3.0), Vec3::new(0.0, 0.5, 0.0), 40.0)),
        environment: None,
    }
}

/// The three kinds, one spot with glTF's default cones, a range on the point light.
fn three_lights() -> Vec<LightData> {
    vec![
        LightData { range: Some(5.0), ..LightData::point("bulb", Vec3::new(0.0, 2.0, 0.0), [1.0, 0.5, 0.25], 10.0) },
        LightData::spot("spot", Vec3::new(1.0, 3.0, 0.0), Vec3::new(0.0, -1.0, 0.0), 0.2, 0.5, [1.0; 3], 4.0),
        LightData {
            kind: LightKind::Spot { inner: None, outer: None },
            ..LightData::point("default cone", Vec3::new(0.0, 1.0, 1.0), [1.0; 3], 1.0)
        },
        LightData::directional("sun", Vec3::new(1.0, -1.0, 0.0), [2.0, 2.0, 2.0], 3.0),
    ]
}

fn close(a: Vec3, b: Vec3) -> bool {
    (a - b).abs().max_element() < 1e-5
}

#[test]
fn lights_are_placed_by_their_nodes_in_the_specs_units() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (mut json, bin) = to_gltf(&ground_spec());
    add_lights(&mut json, &three_lights());
    // A fifth light under a parent node turned 90° about +X and lifted by 1: its −Z turns to +Y.
    json["extensions"]["KHR_lights_punctual"]["lights"]
        .as_array_mut()
        .expect("lights")
        .push(json!({"type": "spot", "spot": {"innerConeAngle": 0.3, "outerConeAngle": 0.3}, "intensity": 2.0}));
    let nodes = json["nodes"].as_array_mut().expect("nodes");
    let child = nodes.len();
    nodes.push(json!({"translation": [0.0, 0.0, 0.5], "extensions": {"KHR_lights_punctual": {"light": 4}}}));
    let s = std::f32::consts::FRAC_1_SQRT_2;
    nodes.push(
        json!({"name": "arm", "translation": [0.0, 1.0, 0.0], "rotation": [s, 0.0, 0.0, s], "children": [child]}),
    );
    let parent = nodes.len() - 1;
    json["scenes"][0]["nodes"].as_array_mut().expect("scene").push(json!(parent));
    // Modelled now: a file may require it.
    json["extensionsRequired"] = json!(["KHR_lights_punctual"]);
    let path = dir.path().join("lit.glb");
    std::fs::write(&path, glb_bytes(&json, &bin)).expect("write");

    let scene = Scene::load(&path).expect("load");
    assert_eq!(scene.lights.len(), 5);
    assert_eq!(scene.features.punctual_lights, 5);
    assert!(scene.features.unmodelled.is_empty(), "{:?}", scene.features.unmodelled);
    match scene.lights[0].light {
        Punctual::Point { position, intensity } => {
            assert!(close(position, Vec3::new(0.0, 2.0, 0.0)), "{position}");
            assert!(close(intensity, Vec3::new(10.0, 5.0, 2.5)), "color × intensity, W/sr: {intensity}");
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(scene.lights[0].name, "bulb");
    match scene.lights[1].light {
        Punctual::Spot { position, direction, intensity, cos_inner, cos_outer } => {
            assert!(close(position, Vec3::new(1.0, 3.0, 0.0)), "{position}");
            assert!(close(direction, Vec3::NEG_Y), "aimed down: {direction}");
            assert!(close(intensity, Vec3::splat(4.0)));
            assert!((cos_inner - 0.2f32.cos()).abs() < 1e-6 && (cos_outer - 0.5f32.cos()).abs() < 1e-6);
        }
        other => panic!("{other:?}"),
    }
    match scene.lights[2].light {
        Punctual::Spot { direction, cos_inner, cos_outer, .. } => {
            assert!(close(direction, Vec3::NEG_Z), "an unrotated node shines along −Z: {direction}");
            assert_eq!(cos_inner, 1.0, "glTF's default innerConeAngle is 0");
            assert!((cos_outer - FRAC_PI_4.cos()).abs() < 1e-6, "default outerConeAngle π/4: {cos_outer}");
        }
        other => panic!("{other:?}"),
    }
    match scene.lights[3].light {
        Punctual::Directional { direction, irradiance } => {
            assert!(close(direction, Vec3::new(1.0, -1.0, 0.0).normalize()), "travels along −Z: {direction}");
            assert!(close(irradiance, Vec3::splat(6.0)), "color × intensity, W/m²: {irradiance}");
        }
        other => panic!("{other:?}"),
    }
    match scene.lights[4].light {
        Punctual::Spot { position, direction, cos_inner, cos_outer, .. } => {
            // Parent: T(0,1,0)·Rx(90°); child: T(0,0,0.5). Rx(90°) takes (0,0,0.5) to (0,−0.5,0).
            assert!(close(position, Vec3::new(0.0, 0.5, 0.0)), "{position}");
            assert!(close(direction, Vec3::Y), "{direction}");
            assert_eq!(cos_inner, cos_outer, "equal angles: a hard edge");
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(scene.lights[4].name, "light 4", "an unnamed light is named by its index");
    let ranged: Vec<&String> = scene.warnings.iter().filter(|w| w.contains("range")).collect();
    assert_eq!(ranged.len(), 1, "range is named once: {:?}", scene.warnings);
}

/// Writes the ground scene with `lights`, then lets `edit` spoil its JSON.
fn spoiled(dir: &Path, name: &str, lights: &[LightData], edit: impl FnOnce(&mut Value)) -> PathBuf {
    let (mut json, bin) = to_gltf(&ground_spec());
    add_lights(&mut json, lights);
    edit(&mut json);
    let path = dir.join(name);
    std::fs::write(&path, glb_bytes(&json, &bin)).expect("write");
    path
}

#[test]
fn bad_lights_are_input_errors_naming_the_file_and_the_light() {
    let dir = tempfile::tempdir().expect("tempdir");
    let point = |intensity: f32, color: [f32; 3]| LightData::point("lamp", Vec3::Y, color, intensity);
    let spot = |inner: f32, outer: f32| LightData::spot("cone", Vec3::Y, Vec3::NEG_Y, inner, outer, [1.0; 3], 1.0);
    type Edit = Box<dyn FnOnce(&mut Value)>;
    let none: fn() -> Edit = || Box::new(|_| {});
    let cases: Vec<(&str, Vec<LightData>, Edit, &str)> = vec![
        ("negative intensity", vec![point(-1.0, [1.0; 3])], none(), "light 0 \"lamp\": intensity"),
        // 1e39 is beyond f32: it reads as infinity.
        (
            "infinite intensity",
            vec![point(1.0, [1.0; 3])],
            Box::new(|v| {
                v["extensions"]["KHR_lights_punctual"]["lights"][0]["intensity"] = json!(1e39);
            }),
            "intensity inf",
        ),
        ("negative color", vec![point(1.0, [1.0, -0.5, 1.0])], none(), "color"),
        (
            "infinite color",
            vec![point(1.0, [1.0; 3])],
            Box::new(|v| {
                v["extensions"]["KHR_lights_punctual"]["lights"][0]["color"] = json!([1.0, 1e39, 1.0]);
            }),
            "color",
        ),
        ("outer beyond π/2", vec![spot(0.1, FRAC_PI_2 + 0.01)], none(), "outerConeAngle"),
        ("outer below inner", vec![spot(0.5, 0.4)], none(), "outerConeAngle"),
        ("negative inner", vec![spot(-0.1, 0.4)], none(), "innerConeAngle"),
        (
            "unknown type",
            vec![point(1.0, [1.0; 3])],
            Box::new(|v| {
                v["extensions"]["KHR_lights_punctual"]["lights"][0]["type"] = json!("area");
            }),
            "unknown light type",
        ),
        (
            "a spot without its cone",
            vec![point(1.0, [1.0; 3])],
            Box::new(|v| {
                v["extensions"]["KHR_lights_punctual"]["lights"][0]["type"] = json!("spot");
            }),
            "\"spot\" cone",
        ),
        (
            "index out of range",
            vec![point(1.0, [1.0; 3])],
            Box::new(|v| {
                let n = v["nodes"].as_array().map_or(0, Vec::len) - 1;
                v["nodes"][n]["extensions"]["KHR_lights_punctual"]["light"] = json!(3);
            }),
            "names KHR_lights_punctual light 3, but the file defines 1",
        ),
        (
            "no lights defined",
            vec![point(1.0, [1.0; 3])],
            Box::new(|v| {
                v["extensions"]["KHR_lights_punctual"]["lights"] = json!([]);
            }),
            "the file defines 0",
        ),
        (
            "a singular node",
            vec![point(1.0, [1.0; 3])],
            Box::new(|v| {
                let n = v["nodes"].as_array().map_or(0, Vec::len) - 1;
                v["nodes"][n]["scale"] = json!([1.0, 0.0, 1.0]);
            }),
            "not finite and invertible",
        ),
    ];
    for (i, (what, lights, edit, says)) in cases.into_iter().enumerate() {
        let name = format!("bad{i}.glb");
        let path = spoiled(dir.path(), &name, &lights, edit);
        let out = run(
            &["render", path.to_str().expect("utf-8"), "--width", "4", "--height", "4", "--spp", "1", "-o", "o.exr"],
            dir.path(),
        );
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{what}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{what}: one line: {err}");
        assert!(err.contains(&name) && err.contains("light") && err.contains(says), "{what}: {err}");
        assert!(!dir.path().join("o.exr").exists(), "{what}: no output file");
    }
    // Equal cone angles are a hard edge, not an error; so is a zero intensity.
    let path = spoiled(dir.path(), "edge.glb", &[spot(0.4, 0.4), point(0.0, [1.0; 3])], |_| {});
    assert_eq!(Scene::load(&path).expect("load").lights.len(), 2);
}

fn job(path: &Path, env: &EnvironmentOptions) -> embrace::error::Result<RenderJob> {
    RenderJob::load(path, &ImageOptions::new(8, 8), env, &RenderOptions::default(), Budget::Spp(1))
}

#[test]
fn light_scale_multiplies_the_punctual_lights_and_joins_the_identity() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("lit.glb");
    write_lit_glb(&ground_spec(), &three_lights(), &path).expect("write");
    let plain = job(&path, &EnvironmentOptions::default()).expect("load");
    let twice = job(&path, &EnvironmentOptions { light_scale: Some(2.0), ..Default::default() }).expect("load");
    for (a, b) in plain.scene.lights.iter().zip(&twice.scene.lights) {
        assert_eq!(a.light.strength() * 2.0, b.light.strength(), "{}", a.name);
    }
    let id = |j: &RenderJob| embrace::partial::Identity::of(j).expect("identity");
    assert!(!id(&plain).settings.contains_key("light_scale"), "absent at 1: old partials keep their identity");
    assert_eq!(id(&twice).settings.get("light_scale"), Some(&json!(2.0)));
    let one = job(&path, &EnvironmentOptions { light_scale: Some(1.0), ..Default::default() }).expect("load");
    assert_eq!(id(&one).hash, id(&plain).hash, "--light-scale 1 is the default");

    for bad in ["-1", "nan", "inf"] {
        let out = run(&["render", path.to_str().expect("utf-8"), "--light-scale", bad, "-o", "o.exr"], dir.path());
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{bad}: {err}");
        assert!(err.contains("--light-scale") && err.trim_end().lines().count() == 1, "{err}");
    }
}

/// The first channel named `name` of an EXR, as floats.
fn channel(path: &Path, name: &str) -> Vec<f32> {
    let img = common::exr_image(path);
    let c = img.channels.iter().find(|c| c.0 == name).unwrap_or_else(|| panic!("no channel {name}"));
    c.1.iter().map(|b| f32::from_bits(*b)).collect()
}

#[test]
fn a_lit_scene_without_a_map_has_a_black_sky() {
    let dir = tempfile::tempdir().expect("tempdir");
    let point = dir.path().join("point.glb");
    write_lit_glb(&ground_spec(), &[LightData::point("bulb", Vec3::Y, [1.0; 3], 5.0)], &point).expect("write");
    // An emissive ceiling out of view, and no punctual light.
    let mut spec = ground_spec();
    spec.meshes.push(ceiling(Vec3::new(0.0, 3.0, 0.0), 0.5, 1));
    let mut glow = MaterialData::phong("glow", [0.0; 3], [0.0; 3], 0.0);
    glow.maps.emissive_factor = [1.0; 3];
    glow.maps.emissive_strength = Some(4.0);
    spec.materials.push(glow);
    let emissive = dir.path().join("emissive.glb");
    write_glb(&spec, &emissive).expect("write");
    for scene in [&point, &emissive] {
        let s = scene.to_str().expect("utf-8");
        let out = run(&["render", s, "--width", "16", "--height", "16", "--spp", "2", "-o", "o.exr"], dir.path());
        let err = stderr(&out);
        assert!(out.status.success(), "{err}");
        assert!(!err.contains("uniform sky") && !err.contains("falls back"), "no sky warning, no fallback note: {err}");
        let r = channel(&dir.path().join("o.exr"), "R");
        // The top row sees only sky: above the ground, below the out-of-view ceiling.
        assert!(r[..16].iter().all(|&v| v == 0.0), "{}: black sky: {:?}", scene.display(), &r[..16]);
        let env = common::exr_image(&dir.path().join("o.exr"));
        assert!(
            env.attributes.contains(&("embrace.environment".into(), "none (black)".into())),
            "{:?}",
            env.attributes
        );
        // --uniform-env asks for the sky.
        let out = run(
            &["render", s, "--width", "16", "--height", "16", "--spp", "2", "--uniform-env", "-o", "u.exr"],
            dir.path(),
        );
        assert!(out.status.success(), "{}", stderr(&out));
        assert!(channel(&dir.path().join("u.exr"), "R")[..16].iter().all(|&v| v == 1.0));
    }
    // A scene with neither lights nor a map keeps the default sky, with its warning.
    let bare = dir.path().join("bare.glb");
    write_glb(&ground_spec(), &bare).expect("write");
    let out = run(
        &["render", bare.to_str().expect("utf-8"), "--width", "8", "--height", "8", "--spp", "1", "-o", "b.exr"],
        dir.path(),
    );
    assert!(stderr(&out).contains("lit by the default uniform sky of radiance 1"), "{}", stderr(&out));
    assert!(channel(&dir.path().join("b.exr"), "R")[..8].iter().all(|&v| v == 1.0));
    // A zero-emission scene with a black --uniform-env still says its strategy fell back.
    let out = run(
        &[
            "render",
            bare.to_str().expect("utf-8"),
            "--width",
            "8",
            "--height",
            "8",
            "--spp",
            "1",
            "--uniform-env",
            "--env-scale",
            "0",
            "-o",
            "z.exr",
        ],
        dir.path(),
    );
    assert!(stderr(&out).contains("falls back"), "{}", stderr(&out));
}

#[test]
fn info_lists_the_lights() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut spec = ground_spec();
    let mut quad = ceiling(Vec3::new(0.0, 3.0, 0.0), 0.5, 1);
    // One zero-area triangle: skipped, and counted.
    quad.indices.extend([0, 1, 1]);
    spec.meshes.push(quad);
    let mut glow = MaterialData::phong("glow", [0.0; 3], [0.0; 3], 0.0);
    glow.maps.emissive_factor = [1.0; 3];
    glow.maps.emissive_strength = Some(2.0);
    spec.materials.push(glow);
    let path = dir.path().join("lit.glb");
    write_lit_glb(&spec, &three_lights(), &path).expect("write");
    let p = path.to_str().expect("utf-8");
    let out = run(&["info", p, "--json"], dir.path());
    assert!(out.status.success(), "{}", stderr(&out));
    let v: Value = serde_json::from_slice(&out.stdout).expect("json");
    let l = &v["lights"];
    assert_eq!(l["punctual"], 4);
    assert_eq!(l["punctual_modelled"], true);
    assert_eq!(l["emissive_triangles"], 2);
    assert_eq!(l["emissive_materials"], 1);
    assert_eq!(l["emissive_material_names"], json!(["glow"]));
    assert_eq!(l["emissive_zero_area_skipped"], 1);
    assert_eq!(l["default_environment"], "black");
    // Φ = π·L·A = π · 2 · 1 m².
    let power = l["emissive_power"][0].as_f64().expect("power");
    assert!((power - 2.0 * std::f64::consts::PI).abs() < 1e-4, "{power}");
    let lights = l["punctual_lights"].as_array().expect("list");
    assert_eq!(lights.len(), 4);
    assert_eq!(lights[0]["type"], "point");
    assert_eq!(lights[0]["position"], json!([0.0, 2.0, 0.0]));
    assert_eq!(lights[0]["intensity"], json!([10.0, 5.0, 2.5]));
    let watts = lights[0]["power"][0].as_f64().expect("power");
    assert!((watts - 40.0 * std::f64::consts::PI).abs() < 1e-3, "4πI: {watts}");
    assert_eq!(lights[3]["type"], "directional");
    assert_eq!(lights[3]["irradiance"], json!([6.0, 6.0, 6.0]));
    assert!(lights[3]["position"].is_null() && lights[3]["power"].is_null());
    assert!((lights[2]["outer_cone_deg"].as_f64().expect("deg") - 45.0).abs() < 1e-3);

    let out = run(&["info", p], dir.path());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("2 emissive triangle(s) in 1 material(s) (glow)"), "{text}");
    assert!(text.contains("1 zero-area emissive triangle(s) skipped"), "{text}");
    assert!(text.contains("4 KHR_lights_punctual light(s)"), "{text}");
    assert!(text.contains("bulb") && text.contains("point at [0.000, 2.000, 0.000]"), "{text}");
    assert!(text.contains("environment none: black"), "{text}");
    assert!(!text.contains("not rendered"), "{text}");
}
