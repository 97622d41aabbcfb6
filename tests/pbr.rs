//! Issue 15's material tests, each against an expectation computed independently of the code
//! it checks: a texture of ones is its factors; a constant normal map is the same tilt given as
//! vertex normals; an emissive diffuse sphere in the furnace shows albedo + emission; a
//! transformed texture is the texture transformed beforehand; TEXCOORD_1 is TEXCOORD_0 moved.

mod common;

use std::path::Path;

use embrace::accel::{self, Backend};
use embrace::env::{Environment, Mapping};
use embrace::film::Film;
use embrace::integrator::{Integrator, Rendered, Settings, Strategy, DEFAULT_MAX_DEPTH};
use embrace::sampling::SamplerKind;
use embrace::scene::procedural::{textured_ground, uv_sphere, write_glb, Maps, MaterialData, SceneSpec, TextureData};
use embrace::scene::Scene;
use embrace::Rgb;
use glam::Vec3;
use serde_json::json;

/// Writes `spec` into `dir` as `name` and loads it.
fn load(dir: &Path, name: &str, spec: &SceneSpec) -> Scene {
    let path = dir.join(name);
    write_glb(spec, &path).expect("write");
    Scene::load(&path).expect("load")
}

/// A sky with a bright warm patch and a blue gradient, so that normals and gloss change the image.
fn sky() -> Environment {
    let (w, h) = (32, 16);
    let mut t = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let up = 1.0 - 2.0 * (y as f32 + 0.5) / h as f32;
            let mut c = Rgb::new(0.3, 0.5, 1.0) * (0.5 + up) + Rgb::splat(0.05);
            if (3..6).contains(&y) && (8..13).contains(&x) {
                c = Rgb::new(8.0, 6.0, 4.0);
            }
            t.push(c.max(Rgb::ZERO));
        }
    }
    Environment::from_texels(w, h, t, Mapping::LatLong, 1.0, 0.0).expect("sky")
}

/// Renders `scene` (its own camera) at `size`² with `spp` samples.
fn render(scene: &Scene, env: &Environment, size: u32, spp: u32, strategy: Strategy) -> Film {
    render_to_depth(scene, env, size, spp, strategy, DEFAULT_MAX_DEPTH).film
}

/// [`render`] with paths of up to `max_depth` hits, and all the render returns.
fn render_to_depth(
    scene: &Scene,
    env: &Environment,
    size: u32,
    spp: u32,
    strategy: Strategy,
    max_depth: u32,
) -> Rendered {
    let camera = scene.camera(None, 1.0).expect("camera");
    let s = Settings {
        strategy,
        sampler: SamplerKind::Random,
        seed: 5,
        threads: 2,
        max_depth,
        ..Settings::new(camera, size, size, spp)
    };
    let acc = accel::build(scene, Backend::default()).expect("accel");
    Integrator::new(scene, acc.as_ref(), env, s).expect("integrator").render(&|_, _| {}).expect("render")
}

/// A camera looking down at the textured ground from above, slightly tilted.
fn above() -> Option<(Vec3, Vec3, f32)> {
    Some((Vec3::new(0.0, 2.2, 1.2), Vec3::ZERO, 45.0))
}

fn quad_scene(material: MaterialData) -> SceneSpec {
    SceneSpec {
        meshes: vec![textured_ground(Vec3::ZERO, 1.0, 0)],
        materials: vec![material],
        camera: above(),
        environment: None,
    }
}

fn same_bits(a: &Film, b: &Film) -> bool {
    a.pixels.iter().zip(&b.pixels).all(|(p, q)| p.to_array().map(f32::to_bits) == q.to_array().map(f32::to_bits))
}

/// The largest per-pixel difference relative to the image's mean.
fn worst_relative(a: &Film, b: &Film) -> f64 {
    let mean = a.pixels.iter().map(|p| p.max_element() as f64).sum::<f64>() / a.pixels.len() as f64;
    a.pixels.iter().zip(&b.pixels).map(|(p, q)| (*p - *q).abs().max_element() as f64).fold(0.0, f64::max) / mean
}

#[test]
fn a_metallic_roughness_texture_of_ones_is_its_factors_and_of_zero_metallic_a_dielectric() {
    let dir = tempfile::tempdir().expect("tempdir");
    let env = sky();
    let plain = MaterialData::pbr("plain", [0.7, 0.5, 0.3], 0.6, 0.35);
    // Nearest: a bilinear blend of four equal texels need not give the texel's exact bits.
    let solid = |c: [u8; 4]| TextureData { nearest: true, ..TextureData::solid(c) };
    let with = |mr: [u8; 4], base: Option<[u8; 4]>| MaterialData {
        maps: Maps { metallic_roughness: Some(solid(mr)), base_color: base.map(solid), ..Maps::default() },
        ..plain.clone()
    };
    let reference = render(&load(dir.path(), "plain.glb", &quad_scene(plain.clone())), &env, 24, 16, Strategy::Mis);
    // B = G = 255 (metallic = roughness = 1 × the factors), base colour texel white.
    let ones = render(
        &load(dir.path(), "ones.glb", &quad_scene(with([0, 255, 255, 255], Some([255; 4])))),
        &env,
        24,
        16,
        Strategy::Mis,
    );
    assert!(same_bits(&reference, &ones), "texels of 1 changed the image");
    // B = 0: metallic 0.6 × 0 = 0, the same as a dielectric of the same factors.
    let dielectric = MaterialData { metallic: 0.0, ..plain.clone() };
    let a = render(&load(dir.path(), "d.glb", &quad_scene(dielectric)), &env, 24, 16, Strategy::Mis);
    let b = render(&load(dir.path(), "b0.glb", &quad_scene(with([0, 255, 0, 255], None))), &env, 24, 16, Strategy::Mis);
    assert!(same_bits(&a, &b), "a metallic texel of 0 is not a dielectric");
    // And the comparison has power: the dielectric is not the metal.
    assert!(worst_relative(&reference, &a) > 0.05);
}

/// A glossy quad whose normal is tilted towards +X by a constant normal map (TANGENT given or
/// made by MikkTSpace) and the same quad with that tilt as its vertex normals.
#[test]
fn a_constant_normal_map_is_the_same_tilt_as_vertex_normals() {
    let dir = tempfile::tempdir().expect("tempdir");
    let env = sky();
    let code = [200u8, 140, 220, 255];
    // Tangent space: (2c − 1) per channel; on the ground T = +X (u), B = +Z (v), N = +Y.
    let m = |c: u8| 2.0 * (c as f32 / 255.0) - 1.0;
    let (x, y, z) = (m(code[0]), m(code[1]), m(code[2]));
    let tilted = Vec3::new(x, z, y).normalize();
    let glossy = MaterialData::phong("glossy", [0.2; 3], [0.6; 3], 40.0);
    let normal_mapped = MaterialData {
        maps: Maps { normal: Some((TextureData::solid(code), 1.0)), ..Maps::default() },
        ..glossy.clone()
    };
    let mut reference = quad_scene(glossy.clone());
    reference.meshes[0].normals = Some(vec![tilted.to_array(); 4]);
    let expected = render(&load(dir.path(), "tilted.glb", &reference), &env, 24, 32, Strategy::Mis);
    let flat = render(&load(dir.path(), "flat.glb", &quad_scene(glossy)), &env, 24, 32, Strategy::Mis);
    assert!(worst_relative(&expected, &flat) > 0.1, "the tilt must show");
    let mut given = quad_scene(normal_mapped.clone());
    // B = w·(N × T) = w·(+Y × +X) = −w·Z must be +Z: w = −1.
    given.meshes[0].tangents = Some(vec![[1.0, 0.0, 0.0, -1.0]; 4]);
    for (name, spec) in [("given.glb", given), ("mikk.glb", quad_scene(normal_mapped))] {
        let scene = load(dir.path(), name, &spec);
        assert!(scene.meshes[0].tangents.is_some(), "{name}: tangents kept");
        let got = render(&scene, &env, 24, 32, Strategy::Mis);
        // The same paths up to f32 rounding of the frame.
        let worst = worst_relative(&expected, &got);
        assert!(worst < 1e-3, "{name}: normal map differs from tilted normals by {worst}");
    }
    // Without a normal map no tangents are stored (memory).
    let scene = load(dir.path(), "plain.glb", &quad_scene(MaterialData::phong("p", [0.5; 3], [0.0; 3], 1.0)));
    assert!(scene.meshes[0].tangents.is_none() && scene.meshes[0].uvs.is_none());
}

/// A flat-shaded diffuse sphere of albedo ρ emitting Le in the furnace (radiance 1) shows
/// exactly ρ + Le: cosine sampling of a Lambertian gives every BRDF sample the weight ρ, and a
/// convex body never sees itself; under mis the light samples add noise but not bias.
#[test]
fn an_emissive_sphere_in_the_furnace_is_albedo_plus_emission() {
    let dir = tempfile::tempdir().expect("tempdir");
    let albedo = 0.5;
    let factor = [0.25, 0.5, 1.0];
    let strength = 2.0;
    let emitted = Rgb::from_array(factor) * strength;
    let spec = SceneSpec {
        meshes: vec![uv_sphere(Vec3::ZERO, 1.0, 24, 48, false, 0)],
        materials: vec![MaterialData {
            maps: Maps { emissive_factor: factor, emissive_strength: Some(strength), ..Maps::default() },
            ..MaterialData::phong("glow", [albedo; 3], [0.0; 3], 0.0)
        }],
        camera: Some((Vec3::new(0.0, 0.0, 4.0), Vec3::ZERO, 40.0)),
        environment: None,
    };
    let scene = load(dir.path(), "glow.glb", &spec);
    let env = Environment::uniform(Rgb::ONE);
    let size = 32;
    let cam = scene.camera(None, 1.0).expect("camera");
    // Pixels whose four corner rays all hit a slightly smaller sphere.
    let hits = |x: f32, y: f32, r: f32| {
        let d = cam.direction(x, y, size, size);
        let b = cam.position.dot(d);
        b * b - (cam.position.length_squared() - r * r) >= 0.0
    };
    let interior = |x: u32, y: u32| {
        [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)].iter().all(|(a, b)| hits(x as f32 + a, y as f32 + b, 0.97))
    };
    for strategy in [Strategy::Bsdf, Strategy::Mis] {
        let film = render(&scene, &env, size, 32, strategy);
        let expected = emitted + Rgb::splat(albedo);
        let (mut n, mut sum, mut var) = (0usize, Rgb::ZERO.as_dvec3(), Rgb::ZERO.as_dvec3());
        for y in 0..size {
            for x in 0..size {
                if interior(x, y) {
                    let k = (y * size + x) as usize;
                    sum += film.pixels[k].as_dvec3();
                    var += film.variance[k].as_dvec3();
                    n += 1;
                }
            }
        }
        assert!(n > 100, "{n} interior pixels");
        let mean = sum / n as f64;
        let se = var.map(f64::sqrt) / n as f64;
        for c in 0..3 {
            let tol = 4.0 * se[c] + 1e-5;
            assert!(
                (mean[c] - expected[c] as f64).abs() <= tol,
                "{strategy:?} channel {c}: {} ≠ {} ± {tol}",
                mean[c],
                expected[c]
            );
        }
        if strategy == Strategy::Bsdf {
            // Every sample is exactly ρ + Le: no variance at all.
            assert!(se.max_element() < 1e-6, "{se}");
        }
    }
}

/// Inside a closed, flat-shaded diffuse sphere of albedo ρ that emits Le, every path bounces
/// until it ends and gathers Le·(1 + ρ + ρ² + …) = Le/(1 − ρ) (cosine samples weigh ρ each, no
/// light gets in): the paths go far past the start of Russian roulette, so an estimate that
/// weighs survivors wrongly, or ends paths it should not, lands away from it.
#[test]
fn inside_an_emissive_enclosure_the_radiance_is_emission_over_one_minus_albedo() {
    let dir = tempfile::tempdir().expect("tempdir");
    let albedo = 0.6;
    let spec = SceneSpec {
        meshes: vec![uv_sphere(Vec3::ZERO, 1.0, 16, 32, false, 0)],
        materials: vec![MaterialData {
            maps: Maps { emissive_factor: [1.0; 3], emissive_strength: Some(1.0), ..Maps::default() },
            ..MaterialData::phong("walls", [albedo; 3], [0.0; 3], 0.0)
        }],
        camera: Some((Vec3::new(0.1, 0.05, 0.2), Vec3::new(0.0, 0.0, -1.0), 60.0)),
        environment: None,
    };
    let scene = load(dir.path(), "enclosure.glb", &spec);
    let env = Environment::uniform(Rgb::ONE);
    for strategy in [Strategy::Bsdf, Strategy::Mis] {
        // Depth 64: the series' remainder ρ⁶⁴/(1 − ρ) is 10⁻¹⁴.
        let out = render_to_depth(&scene, &env, 16, 16, strategy, 64);
        let n = out.film.pixels.len() as f64;
        let mean = out.film.pixels.iter().map(|p| p.x as f64).sum::<f64>() / n;
        let se = out.film.variance.iter().map(|v| v.x as f64).sum::<f64>().sqrt() / n;
        let expected = 1.0 / (1.0 - albedo as f64);
        eprintln!("{strategy:?}: {mean} ± {se}, expected {expected}");
        // The roulette's own noise: without it every path would gather exactly the series.
        assert!(se > 1e-3, "{strategy:?}: standard error {se}");
        assert!((mean - expected).abs() <= 4.0 * se, "{strategy:?}: {mean} ≠ {expected} ± {}", 4.0 * se);
        assert_eq!(out.invalid_samples, 0);
    }
}

/// A 4×4 texture of distinct texels, read nearest.
fn pattern(w: u32, h: u32, f: impl Fn(u32, u32) -> (u32, u32)) -> TextureData {
    let base = |i: u32, j: u32| [(40 + 50 * i) as u8, (30 + 60 * j) as u8, (200 - 20 * (i + j)) as u8, 255];
    let mut rgba = Vec::new();
    for j in 0..h {
        for i in 0..w {
            let (a, b) = f(i, j);
            rgba.extend(base(a, b));
        }
    }
    TextureData { nearest: true, ..TextureData::new(w, h, rgba) }
}

fn base_textured(t: TextureData) -> MaterialData {
    MaterialData {
        maps: Maps { base_color: Some(t), ..Maps::default() },
        ..MaterialData::phong("tex", [0.9; 3], [0.0; 3], 0.0)
    }
}

#[test]
fn a_transformed_texture_is_the_texture_transformed_beforehand() {
    let dir = tempfile::tempdir().expect("tempdir");
    let env = Environment::uniform(Rgb::ONE);
    // S = (1, 2), R = π/2, T = (0.25, 0): u' = 2v + 0.25, v' = −u (cos π/2 ≈ 0 terms aside).
    // Nearest on 4×4 with REPEAT: column ⌊4u'⌋ = (⌊8v⌋ + 1) mod 4, row ⌊4v'⌋ mod 4 = 3 − ⌊4u⌋,
    // so the same image is a 4×8 texture P(i, j) = T((j + 1) mod 4, 3 − i) read untransformed.
    let transformed = TextureData {
        transform: Some(json!({"offset": [0.25, 0.0], "rotation": std::f32::consts::FRAC_PI_2, "scale": [1.0, 2.0]})),
        ..pattern(4, 4, |i, j| (i, j))
    };
    let pre = pattern(4, 8, |i, j| ((j + 1) % 4, 3 - i));
    let a = render(&load(dir.path(), "t.glb", &quad_scene(base_textured(transformed))), &env, 32, 4, Strategy::Bsdf);
    let b = render(&load(dir.path(), "p.glb", &quad_scene(base_textured(pre))), &env, 32, 4, Strategy::Bsdf);
    let untransformed = render(
        &load(dir.path(), "u.glb", &quad_scene(base_textured(pattern(4, 4, |i, j| (i, j))))),
        &env,
        32,
        4,
        Strategy::Bsdf,
    );
    assert!(worst_relative(&a, &untransformed) > 0.1, "the transform must show");
    // Samples that land within f32 rounding of a texel edge may pick the neighbour: allow a few.
    let differ = a.pixels.iter().zip(&b.pixels).filter(|(p, q)| (**p - **q).abs().max_element() > 1e-5).count();
    assert!(differ <= 4, "{differ} of {} pixels differ", a.pixels.len());
}

#[test]
fn texcoord_1_is_texcoord_0_moved() {
    let dir = tempfile::tempdir().expect("tempdir");
    let env = Environment::uniform(Rgb::ONE);
    let set0 = quad_scene(base_textured(pattern(4, 4, |i, j| (i, j))));
    let mut set1 = quad_scene(base_textured(TextureData { tex_coord: 1, ..pattern(4, 4, |i, j| (i, j)) }));
    // Set 1 holds the UVs; set 0 something else that must not be read.
    set1.meshes[0].uvs1 = set1.meshes[0].uvs.clone();
    set1.meshes[0].uvs = Some(vec![[0.9, 0.1]; 4]);
    let s1 = load(dir.path(), "s1.glb", &set1);
    assert!(s1.meshes[0].uvs.is_none() && s1.meshes[0].uvs1.is_some(), "only the set a texture reads is kept");
    let a = render(&load(dir.path(), "s0.glb", &set0), &env, 24, 4, Strategy::Bsdf);
    let b = render(&s1, &env, 24, 4, Strategy::Bsdf);
    assert!(same_bits(&a, &b));
}

#[test]
fn a_texture_on_texcoord_2_is_dropped_with_a_warning_not_refused() {
    // SPEC section 4: a feature embrace does not model is named in a warning, not an error.
    let dir = tempfile::tempdir().expect("tempdir");
    let env = Environment::uniform(Rgb::ONE);
    let plain = quad_scene(MaterialData::phong("tex", [0.9; 3], [0.0; 3], 0.0));
    let high = quad_scene(base_textured(TextureData { tex_coord: 2, ..pattern(4, 4, |i, j| (i, j)) }));
    let s = load(dir.path(), "high.glb", &high);
    assert!(s.materials[0].base_color_texture.is_none(), "the texture on TEXCOORD_2 is dropped");
    assert!(s.features.unmodelled.iter().any(|f| f.contains("TEXCOORD_2")), "{:?}", s.features.unmodelled);
    let a = render(&load(dir.path(), "plain.glb", &plain), &env, 24, 4, Strategy::Bsdf);
    assert!(same_bits(&a, &render(&s, &env, 24, 4, Strategy::Bsdf)), "renders as the untextured factors");
}

#[test]
fn info_lists_textures_by_kind_and_unmodelled_features() {
    let dir = tempfile::tempdir().expect("tempdir");
    let spec = quad_scene(MaterialData {
        maps: Maps {
            base_color: Some(TextureData::solid([200, 100, 50, 255])),
            occlusion: Some(TextureData::solid([255; 4])),
            emissive: Some(TextureData {
                tex_coord: 0,
                transform: Some(json!({"scale": [2.0, 2.0]})),
                ..TextureData::solid([255; 4])
            }),
            emissive_factor: [1.0, 0.5, 0.0],
            ..Maps::default()
        },
        ..MaterialData::pbr("m", [1.0; 3], 0.0, 0.5)
    });
    let (mut json, bin) = embrace::scene::procedural::to_gltf(&spec);
    json["extensionsUsed"].as_array_mut().expect("used").push(json!("KHR_lights_punctual"));
    json["extensionsUsed"].as_array_mut().expect("used").push(json!("KHR_materials_clearcoat"));
    json["animations"] = json!([]);
    let path = dir.path().join("info.glb");
    std::fs::write(&path, embrace::scene::procedural::glb_bytes(&json, &bin)).expect("write");
    let out = std::process::Command::new(common::bin()).args(["info", "--json"]).arg(&path).output().expect("run");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    let kinds: Vec<&str> =
        v["materials"][0]["textures"].as_array().expect("textures").iter().filter_map(|t| t["kind"].as_str()).collect();
    assert_eq!(kinds, ["baseColor", "emissive", "occlusion"]);
    assert_eq!(v["materials"][0]["textures"][1]["transformed"], json!(true));
    assert_eq!(v["materials"][0]["textures"][2]["used"], json!(false));
    let unmodelled = v["unmodelled"].to_string();
    assert!(unmodelled.contains("KHR_materials_clearcoat"), "{unmodelled}");
    // Modelled extensions are not named.
    assert!(!unmodelled.contains("KHR_texture_transform"), "{unmodelled}");
    assert!(!unmodelled.contains("KHR_lights_punctual"), "{unmodelled}");
    assert!(v["notes"].to_string().contains("occlusionTexture"));
    // An unknown required extension is still refused, naming it.
    json["extensionsRequired"] = json!(["KHR_texture_transform", "EXT_meshopt_compression"]);
    std::fs::write(&path, embrace::scene::procedural::glb_bytes(&json, &bin)).expect("write");
    let out = std::process::Command::new(common::bin()).args(["info"]).arg(&path).output().expect("run");
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("EXT_meshopt_compression") && !err.contains("KHR_texture_transform"), "{err}");
}
