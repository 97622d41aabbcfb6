//! Alpha cut-outs (glTF alphaMode MASK, BLEND as MASK at 0.5): the environment shows exactly
//! through the holes, shadow rays pass through them, both backends cut out the same points, and
//! the cutoff, BLEND and OPAQUE rules hold (SPEC section 4).

mod common;

use std::path::{Path, PathBuf};

use embrace::accel::{self, Backend};
use embrace::env::Environment;
use embrace::film::Film;
use embrace::integrator::{Integrator, Settings, Strategy};
use embrace::scene::procedural::{glb_bytes, ground, to_gltf, MaterialData, MeshData, SceneSpec};
use embrace::scene::{Camera, Scene};
use embrace::Rgb;
use glam::Vec3;
use serde_json::Value;

/// The environment's constant radiance (distinct channels, so a mixed-up lookup shows).
const SKY: Rgb = Rgb::new(0.25, 0.5, 1.0);
/// The quad's diffuse albedo (Phong extras; the texture is white, so it leaves ρd alone).
const ALBEDO: f32 = 0.5;
/// Image size, and where the quad sits in it: the camera at z = `DIST` sees the plane z = 0
/// over [−`HALF_VIEW`, `HALF_VIEW`]², so the quad [−1, 1]² spans pixels 3.2 .. 28.8.
const SIZE: u32 = 32;
const DIST: f32 = 3.0;
const HALF_VIEW: f32 = 1.25;
/// The checker: `TEXELS`² texels in `CELLS`² cells; cell (i, j) is a hole when i + j is odd.
const TEXELS: u32 = 16;
const CELLS: u32 = 4;

/// A quad [−1, 1]² in the plane z = 0 facing +Z, uv (0, 0) at its top-left corner (−1, 1).
fn quad(material: usize) -> (MeshData, Vec<[f32; 2]>) {
    let positions = vec![[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]];
    let mesh = MeshData {
        positions,
        normals: None,
        indices: vec![0, 1, 2, 0, 2, 3],
        material,
        uvs: None,
        uvs1: None,
        tangents: None,
    };
    (mesh, vec![[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]])
}

/// RGBA8 texels of the checker: white, alpha 0 in holes and 255 elsewhere (`opaque_alpha` there).
fn checker(opaque_alpha: u8) -> Vec<u8> {
    let cell = TEXELS / CELLS;
    let mut px = Vec::new();
    for y in 0..TEXELS {
        for x in 0..TEXELS {
            let hole = (x / cell + y / cell) % 2 == 1;
            px.extend([255, 255, 255, if hole { 0 } else { opaque_alpha }]);
        }
    }
    px
}

/// Writes the checker quad (with a texture of the given opaque-cell alpha, if any) with material
/// settings `edit` applied, as `name` in `dir`.
fn checker_scene(dir: &Path, name: &str, texture_alpha: Option<u8>, edit: impl FnOnce(&mut Value)) -> PathBuf {
    checker_scene_in(dir, name, texture_alpha, false, edit)
}

/// [`checker_scene`], with an opaque diffuse backdrop at z = −0.5 when `backdrop`.
fn checker_scene_in(
    dir: &Path,
    name: &str,
    texture_alpha: Option<u8>,
    backdrop: bool,
    edit: impl FnOnce(&mut Value),
) -> PathBuf {
    let (mesh, uvs) = quad(0);
    let mut spec = SceneSpec {
        meshes: vec![mesh],
        materials: vec![MaterialData::phong("checker", [ALBEDO; 3], [0.0; 3], 0.0)],
        ..Default::default()
    };
    if backdrop {
        let (mut back, _) = quad(1);
        for p in &mut back.positions {
            *p = [p[0] * 3.0, p[1] * 3.0, -0.5];
        }
        spec.meshes.push(back);
        spec.materials.push(MaterialData::phong("backdrop", [0.8, 0.6, 0.4], [0.1; 3], 20.0));
    }
    let (mut json, mut bin) = to_gltf(&spec);
    if let Some(a) = texture_alpha {
        common::add_base_color_texture(&mut json, &mut bin, 0, &uvs, 0, (TEXELS, TEXELS), &checker(a), true);
    }
    edit(&mut json);
    let path = dir.join(name);
    std::fs::write(&path, glb_bytes(&json, &bin)).expect("write scene");
    path
}

fn camera() -> Camera {
    let yfov = 2.0 * (HALF_VIEW / DIST).atan();
    Camera { position: Vec3::new(0.0, 0.0, DIST), right: Vec3::X, up: Vec3::Y, forward: Vec3::NEG_Z, yfov, ortho: None }
}

fn render(scene: &Scene, backend: Backend, strategy: Strategy, env: &Environment, spp: u32) -> Film {
    let accel = accel::build(scene, backend).expect("build");
    let settings = Settings { strategy, threads: 2, ..Settings::new(camera(), SIZE, SIZE, spp) };
    let out =
        Integrator::new(scene, accel.as_ref(), env, settings).expect("integrator").render(&|_, _| {}).expect("render");
    assert_eq!(out.invalid_samples, 0);
    out.film
}

/// What pixel (x, y)'s whole footprint on the plane z = 0 lies in.
#[derive(Debug, PartialEq)]
enum Footprint {
    /// Off the quad.
    Outside,
    /// Inside a hole of the checker, more than half a texel from its edges (so even a bilinear
    /// lookup reads alpha 0 there).
    Hole,
    /// Inside an opaque cell, as far from its edges.
    Opaque,
    /// Straddles an edge.
    Mixed,
}

fn footprint(x: u32, y: u32) -> Footprint {
    // The camera maps pixel coordinates affinely onto the plane: X = HALF_VIEW·(2x/SIZE − 1).
    let plane = |p: f64| HALF_VIEW as f64 * (2.0 * p / SIZE as f64 - 1.0);
    let (x0, x1) = (plane(x as f64), plane(x as f64 + 1.0));
    let (y0, y1) = (-plane(y as f64 + 1.0), -plane(y as f64));
    if x1 < -1.0 || x0 > 1.0 || y1 < -1.0 || y0 > 1.0 {
        return Footprint::Outside;
    }
    // Texel coordinates: s = (X + 1)/2·TEXELS, t = (1 − Y)/2·TEXELS.
    let tex = |a: f64| (a + 1.0) / 2.0 * TEXELS as f64;
    let (s0, s1, t0, t1) = (tex(x0), tex(x1), tex(-y1), tex(-y0));
    let cell = (TEXELS / CELLS) as f64;
    let margin = 0.5 + 0.01;
    let inside = |a0: f64, a1: f64| {
        let c = (a0 / cell).floor();
        (a0 >= c * cell + margin && a1 <= (c + 1.0) * cell - margin).then_some(c as i64)
    };
    match (inside(s0, s1), inside(t0, t1)) {
        (Some(i), Some(j)) if (i + j) % 2 == 1 => Footprint::Hole,
        (Some(_), Some(_)) => Footprint::Opaque,
        _ => Footprint::Mixed,
    }
}

fn close(a: Rgb, b: Rgb, rel: f32) -> bool {
    (a - b).abs().max_element() <= rel * b.abs().max_element()
}

#[test]
fn the_environment_shows_exactly_through_the_holes_of_a_mask_checker() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = checker_scene(dir.path(), "checker.glb", Some(255), |j| common::set_alpha(j, 0, "MASK", None, 1.0));
    let scene = Scene::load(&path).expect("load");
    assert!(scene.has_cutouts() && scene.cutout(0).is_some());
    let env = Environment::uniform(SKY);
    let mut counts = [0usize; 3];
    for (&backend, strategy) in
        accel::COMPILED.iter().flat_map(|b| [Strategy::Bsdf, Strategy::Env, Strategy::Mis].map(|s| (b, s)))
    {
        let film = render(&scene, backend, strategy, &env, 16);
        let mut noisy = Vec::new();
        for y in 0..SIZE {
            for x in 0..SIZE {
                let (c, at) = (film.at(x, y), footprint(x, y));
                match at {
                    Footprint::Outside | Footprint::Hole => {
                        assert_eq!(c, SKY, "{strategy:?}: pixel ({x}, {y}) {at:?} must be the sky exactly")
                    }
                    // The flat quad sees the whole sky: ρ·L exactly per BRDF sample, ρ·L within
                    // the noise of light sampling otherwise.
                    Footprint::Opaque if strategy == Strategy::Bsdf => {
                        assert!(close(c, SKY * ALBEDO, 1e-5), "pixel ({x}, {y}): {c} against {}", SKY * ALBEDO)
                    }
                    Footprint::Opaque => noisy.push(c.z as f64),
                    Footprint::Mixed => {}
                }
                match at {
                    Footprint::Hole => counts[0] += 1,
                    Footprint::Opaque => counts[1] += 1,
                    Footprint::Outside => counts[2] += 1,
                    Footprint::Mixed => {}
                }
            }
        }
        if !noisy.is_empty() {
            let n = noisy.len() as f64;
            let mean = noisy.iter().sum::<f64>() / n;
            let se = (noisy.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt();
            let want = (SKY.z * ALBEDO) as f64;
            // Env sampling is noisy; mis is not here (a constant map leaves its compensated light
            // distribution empty, so it samples the BRDF alone: ρ·L exactly).
            assert_eq!(se > 0.0, strategy == Strategy::Env, "{strategy:?}: noise {se}");
            let tol = (4.0 * se).max(1e-5 * want);
            assert!((mean - want).abs() < tol, "{strategy:?}: quad {mean} ± {se} against {want}");
        }
    }
    // Not vacuous: 8 holes and 8 opaque cells of ~4×4 clean pixels each, and a border.
    assert!(counts.iter().all(|&n| n >= 3 * 8 * 9 * accel::COMPILED.len()), "{counts:?}");
}

#[test]
fn both_backends_cut_out_the_same_points() {
    if !accel::COMPILED.contains(&Backend::Embree) {
        eprintln!("note: built without Embree; the cross-backend check needs both backends");
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    // Bilinear alpha (half-transparent texels at cell edges are cut or kept by the exact uv) and
    // a cutoff that is not 0.5, on the checker in front of a backdrop: camera rays, bounces and
    // the backdrop's shadow rays all meet the cut-outs.
    let path = checker_scene_in(dir.path(), "both.glb", Some(200), true, |j| {
        common::set_alpha(j, 0, "MASK", Some(0.3), 0.9);
        j["samplers"][0]["magFilter"] = serde_json::json!(9729);
        j["samplers"][0]["minFilter"] = serde_json::json!(9729);
    });
    let scene = Scene::load(&path).expect("load");
    // A map with a bright patch, so that env and mis trace shadow rays towards it.
    let texels = (0..16 * 8).map(|i| if i % 16 == 3 && i / 16 == 2 { Rgb::splat(40.0) } else { SKY }).collect();
    let env = Environment::from_texels(16, 8, texels, embrace::env::Mapping::LatLong, 1.0, 0.0).expect("map");
    for strategy in [Strategy::Bsdf, Strategy::Env, Strategy::Mis] {
        let a = render(&scene, Backend::Embree, strategy, &env, 8);
        let b = render(&scene, Backend::Obvhs, strategy, &env, 8);
        let bits = |f: &Film| f.pixels.iter().flat_map(|p| p.to_array().map(f32::to_bits)).collect::<Vec<_>>();
        assert_eq!(bits(&a), bits(&b), "{strategy:?}: Embree and obvhs images differ");
    }
}

#[test]
fn both_backends_agree_ray_by_ray_on_a_masked_soup() {
    // Hits and occlusion of many random rays through stacked checker quads, with every backend.
    let dir = tempfile::tempdir().expect("tempdir");
    let mut meshes = Vec::new();
    let mut uvs = Vec::new();
    for k in 0..4 {
        let (mut m, uv) = quad(0);
        for p in &mut m.positions {
            p[2] = -0.3 * k as f32;
            p[0] += 0.1 * k as f32;
        }
        meshes.push(m);
        uvs.push(uv);
    }
    let spec = SceneSpec {
        meshes,
        materials: vec![MaterialData::phong("checker", [ALBEDO; 3], [0.0; 3], 0.0)],
        ..Default::default()
    };
    let (mut json, mut bin) = to_gltf(&spec);
    for (i, uv) in uvs.iter().enumerate() {
        common::add_base_color_texture(&mut json, &mut bin, i, uv, 0, (TEXELS, TEXELS), &checker(255), false);
    }
    common::set_alpha(&mut json, 0, "MASK", None, 1.0);
    let path = dir.path().join("soup.glb");
    std::fs::write(&path, glb_bytes(&json, &bin)).expect("write");
    let scene = Scene::load(&path).expect("load");
    let accels: Vec<_> = accel::COMPILED.iter().map(|&b| accel::build(&scene, b).expect("build")).collect();
    let mut rng = embrace::sampling::xorshift::XorShift64::new(7);
    let (mut hits, mut cut) = (0, 0);
    for _ in 0..20_000 {
        let org = Vec3::new(rng.next_f32() * 3.0 - 1.5, rng.next_f32() * 3.0 - 1.5, 2.0);
        let target = Vec3::new(rng.next_f32() * 2.4 - 1.2, rng.next_f32() * 2.4 - 1.2, -1.0);
        let ray = accel::Ray::new(org, target - org);
        let want = accels[0].intersect(&ray);
        let opaque_first = (0..4u32)
            .filter_map(|g| {
                accel::refine_hit(&scene.meshes[g as usize], g, 0, &ray)
                    .or_else(|| accel::refine_hit(&scene.meshes[g as usize], g, 1, &ray))
            })
            .min_by(|a, b| a.t.total_cmp(&b.t));
        cut += (opaque_first.is_some() && opaque_first.map(|h| h.t) != want.map(|h| h.t)) as usize;
        if let Some(h) = want {
            hits += 1;
            assert!(!scene.cut_out(h.geom, h.prim, h.u, h.v), "a closest hit in a hole: {h:?}");
        }
        for a in &accels[1..] {
            assert_eq!(a.intersect(&ray), want, "{} against {}: {ray:?}", a.name(), accels[0].name());
        }
        for a in &accels {
            assert_eq!(a.occluded(&ray), want.is_some(), "{}: {ray:?}", a.name());
        }
    }
    assert!(hits > 5000 && cut > 2000, "hits {hits}, first quad cut out {cut}");
}

/// The ground (ρ = `ALBEDO`, y = 0) seen from just above, under a black occluder quad at y = 0.5
/// whose material is edited by `edit`, lit by a uniform white sky; returns the mean of the red channel
/// over the image and its standard error.
fn under_occluder(
    dir: &Path,
    name: &str,
    backend: Backend,
    strategy: Strategy,
    edit: impl FnOnce(&mut Value),
) -> (f64, f64) {
    let spec = SceneSpec {
        meshes: vec![ground(Vec3::ZERO, 2.0, 0), ground(Vec3::new(0.0, 0.5, 0.0), 4.0, 1)],
        materials: vec![
            MaterialData::phong("ground", [ALBEDO; 3], [0.0; 3], 0.0),
            MaterialData::phong("occluder", [0.0; 3], [0.0; 3], 0.0),
        ],
        ..Default::default()
    };
    let (mut json, bin) = to_gltf(&spec);
    edit(&mut json);
    let path = dir.join(name);
    std::fs::write(&path, glb_bytes(&json, &bin)).expect("write");
    let scene = Scene::load(&path).expect("load");
    // Between the two, looking down: camera rays never meet the occluder, shadow rays do.
    let cam = Camera {
        position: Vec3::new(0.0, 0.4, 0.0),
        right: Vec3::X,
        up: Vec3::NEG_Z,
        forward: Vec3::NEG_Y,
        yfov: 0.5,
        ortho: None,
    };
    let accel = accel::build(&scene, backend).expect("build");
    let settings = Settings { strategy, threads: 2, ..Settings::new(cam, 16, 16, 16) };
    let env = Environment::uniform(Rgb::ONE);
    let film = Integrator::new(&scene, accel.as_ref(), &env, settings)
        .expect("integrator")
        .render(&|_, _| {})
        .expect("render")
        .film;
    let v: Vec<f64> = film.pixels.iter().map(|p| p.x as f64).collect();
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

#[test]
fn shadow_rays_pass_through_cut_outs() {
    let dir = tempfile::tempdir().expect("tempdir");
    // Occluder alpha 0.3 under cutoff 0.5: cut out everywhere. The ground then sees the whole
    // sky, radiance ρ·1, by light sampling alone (env: shadow rays) and by MIS.
    for (&backend, strategy) in accel::COMPILED.iter().flat_map(|b| [Strategy::Env, Strategy::Mis].map(|s| (b, s))) {
        let cut = |j: &mut Value| common::set_alpha(j, 1, "MASK", None, 0.3);
        let (mean, se) = under_occluder(dir.path(), "cut.glb", backend, strategy, cut);
        // Env: shadow rays carry all the light, with noise. Mis: a constant map leaves its
        // compensated light distribution empty, so only BRDF-sampled rays, exactly ρ each.
        assert_eq!(se > 0.0, strategy == Strategy::Env, "{backend} {strategy:?}: noise {se}");
        let tol = (4.0 * se).max(1e-5);
        assert!((mean - ALBEDO as f64).abs() < tol, "{strategy:?}: {mean} ± {se} against {ALBEDO}");
        // The same occluder opaque shadows the ground by far more than the noise.
        let opaque = |j: &mut Value| common::set_alpha(j, 1, "OPAQUE", None, 0.3);
        let (dark, se2) = under_occluder(dir.path(), "opaque.glb", backend, strategy, opaque);
        assert!(dark < ALBEDO as f64 - 10.0 * (se + se2), "{strategy:?}: opaque occluder {dark} ± {se2}");
    }
}

/// The centre pixel of the checker scene without a texture, the material edited by `edit`:
/// whether it shows the quad (true) or the sky behind it.
fn quad_visible(dir: &Path, name: &str, texture_alpha: Option<u8>, edit: impl FnOnce(&mut Value)) -> (bool, Scene) {
    let path = checker_scene(dir, name, texture_alpha, edit);
    let scene = Scene::load(&path).expect("load");
    let film = render(&scene, Backend::default(), Strategy::Bsdf, &Environment::uniform(SKY), 4);
    // Pixel (18, 17)'s footprint lies inside cell (2, 2) of the checker, an opaque one.
    assert_eq!(footprint(18, 17), Footprint::Opaque);
    let c = film.at(18, 17);
    let visible = close(c, SKY * ALBEDO, 1e-5);
    assert!(visible || c == SKY, "{name}: {c} is neither the quad nor the sky");
    (visible, scene)
}

#[test]
fn alpha_cutoff_blend_and_opaque_rules() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let case = |name: &str, mode: &'static str, cutoff: Option<f32>, factor: f32| {
        quad_visible(d, name, None, move |j| common::set_alpha(j, 0, mode, cutoff, factor))
    };
    // alphaCutoff is respected: kept at alpha ≥ cutoff, cut out below.
    assert!(case("a.glb", "MASK", Some(0.2), 0.3).0, "alpha 0.3, cutoff 0.2: opaque");
    assert!(!case("b.glb", "MASK", Some(0.5), 0.3).0, "alpha 0.3, cutoff 0.5: cut out");
    assert!(!case("c.glb", "MASK", None, 0.3).0, "alpha 0.3, default cutoff 0.5: cut out");
    assert!(case("d.glb", "MASK", None, 0.5).0, "alpha 0.5 = cutoff: kept");
    // BLEND: MASK at 0.5 whatever alphaCutoff says, with one warning naming the material.
    let (visible, scene) = case("e.glb", "BLEND", Some(0.1), 0.4);
    assert!(!visible, "BLEND alpha 0.4 cuts out at 0.5");
    let w: Vec<&String> = scene.warnings.iter().filter(|w| w.contains("BLEND")).collect();
    assert_eq!(w.len(), 1, "{:?}", scene.warnings);
    assert!(w[0].contains("\"checker\"") && w[0].contains("MASK"), "{}", w[0]);
    assert!(case("f.glb", "BLEND", None, 0.6).0, "BLEND alpha 0.6 is kept");
    // OPAQUE (the default) ignores alpha, textured or not, and costs nothing: no cut-outs.
    let (visible, scene) = case("g.glb", "OPAQUE", Some(0.9), 0.0);
    assert!(visible && !scene.has_cutouts());
    let (visible, scene) = quad_visible(d, "h.glb", Some(0), |_| {});
    assert!(visible && !scene.has_cutouts(), "an OPAQUE material with a fully transparent texture");
    // The same texture MASKed: every texel alpha 0, all cut out.
    let (visible, scene) = quad_visible(d, "i.glb", Some(0), |j| common::set_alpha(j, 0, "MASK", None, 1.0));
    assert!(!visible && scene.has_cutouts());
    // A negative cutoff is refused, naming the material.
    let path = checker_scene(d, "bad.glb", None, |j| common::set_alpha(j, 0, "MASK", Some(-0.5), 1.0));
    let err = Scene::load(&path).expect_err("negative alphaCutoff").to_string();
    assert!(err.contains("alphaCutoff") && err.contains("bad.glb"), "{err}");
}
