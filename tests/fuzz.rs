//! Mutation fuzzing of every file embrace reads (issue 12): glTF/GLB scenes and `.hdr`/`.exr`
//! maps, damaged the way a fuzzer damages them, must each end in success or an input error —
//! never a panic, an abort or a hang.
//!
//! Seeds: the bundled `scenes/*.glb` and `scenes/sky.hdr`, small generated `.glb` (one with
//! alpha cut-outs: a MASK texture and a BLEND material, one lit by KHR_lights_punctual lights and
//! an emissive quad), `.gltf` (embedded and external
//! buffers), `.hdr` and `.exr` files, and a few files of `../shared/assets` when present. Mutations: bit flips, truncation, runs of one byte,
//! duplicated chunks, extreme numbers written into a glTF's JSON (0, −1, 2³¹−1, 10⁹, 2³², huge
//! floats, "NaN" strings), extreme floats written into a GLB's binary chunk, damaged `.hdr`/`.exr`
//! headers.
//!
//! Every case runs in-process through the library (load, build each compiled backend, an 8×8
//! 1-spp render) on a thread of its own with a deadline, inside `catch_unwind`; a failure names the
//! case and the seed that makes it again. A handful run through the CLI binary in a child process
//! with a timeout, so that an abort shows as a signal. If the test binary itself dies of a signal
//! (an abort in C code in-process), `fuzz-last-case` in cargo's target tmp folder names the case.
//!
//! A long session: `FUZZ_CASES=100000 FUZZ_SEED=1 cargo test --release --features obvhs --test
//! fuzz -- --ignored --nocapture` (FUZZ_CASES in-process cases, a fiftieth of them through the CLI).

mod common;

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};

use embrace::accel;
use embrace::env::{Environment, Mapping};
use embrace::error::Error;
use embrace::integrator::{Integrator, Settings};
use embrace::scene::procedural::{
    add_lights, ceiling, glb_bytes, ground, textured_ground, to_gltf, uv_sphere, LightData, Maps, MaterialData,
    SceneSpec, TextureData,
};
use embrace::scene::Scene;
use embrace::Rgb;
use glam::Vec3;
use rand_core::{RngCore, SeedableRng};
use rand_pcg::Pcg64;
use serde_json::{json, Value};

/// How long one in-process case may take (debug build, both backends) before it counts as a hang.
const CASE_LIMIT: Duration = Duration::from_secs(30);
/// How long one CLI run may take.
const CLI_LIMIT: Duration = Duration::from_secs(60);
/// The default seed of the suite's runs.
const SEED: u64 = 0x12_f022;

/// A file to mutate, with the files it refers to (written unchanged next to it).
#[derive(Clone)]
struct Seed {
    name: String,
    ext: &'static str,
    bytes: Vec<u8>,
    companions: Vec<(String, Vec<u8>)>,
}

impl Seed {
    fn new(name: &str, ext: &'static str, bytes: Vec<u8>) -> Self {
        Seed { name: name.into(), ext, bytes, companions: Vec::new() }
    }
    fn is_scene(&self) -> bool {
        matches!(self.ext, "glb" | "gltf")
    }
}

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A small scene with a camera and a map named in its extras.
fn small_spec() -> SceneSpec {
    SceneSpec {
        meshes: vec![uv_sphere(Vec3::new(0.0, 0.5, 0.0), 0.5, 4, 6, true, 0), ground(Vec3::ZERO, 2.0, 1)],
        materials: vec![
            MaterialData::phong("glossy", [0.3, 0.2, 0.1], [0.5, 0.4, 0.3], 50.0),
            MaterialData::pbr("pbr", [0.5; 3], 0.2, 0.5),
        ],
        camera: Some((Vec3::new(0.0, 1.0, 3.0), Vec3::ZERO, 40.0)),
        environment: Some(json!({"uri": "sky.hdr", "mapping": "latlong", "scale": 1.0})),
    }
}

/// [`small_spec`] plus a quad with every texture kind (base colour, metallic-roughness, normal,
/// emissive with strength, occlusion; one through KHR_texture_transform, one through
/// TEXCOORD_1), so that mutations reach the texture, tangent and emission code too.
fn textured_spec() -> SceneSpec {
    let texel = |c: [u8; 4]| TextureData::new(2, 2, c.repeat(4));
    let mut quad = textured_ground(Vec3::new(0.0, 0.01, 0.0), 0.5, 2);
    quad.uvs1 = quad.uvs.clone();
    let maps = Maps {
        base_color: Some(texel([200, 150, 100, 255])),
        metallic_roughness: Some(TextureData {
            transform: Some(json!({"offset": [0.5, 0.25], "rotation": 0.3, "scale": [2.0, 1.0], "texCoord": 1})),
            ..texel([0, 128, 200, 255])
        }),
        normal: Some((TextureData { nearest: true, ..texel([160, 128, 230, 255]) }, 0.8)),
        emissive: Some(TextureData { tex_coord: 1, ..texel([255, 128, 0, 255]) }),
        occlusion: Some(texel([255; 4])),
        emissive_factor: [1.0, 0.5, 0.25],
        emissive_strength: Some(3.0),
    };
    let mut spec = small_spec();
    spec.meshes.push(quad);
    spec.materials.push(MaterialData { maps, ..MaterialData::pbr("textured", [1.0; 3], 0.5, 0.7) });
    spec
}

/// [`small_spec`] without a map, lit by an emissive ceiling quad and a point, a spot (with a range)
/// and a directional light: mutations reach the light loader (and, through the CLI, the black
/// default sky of a lit scene).
fn lit_gltf() -> (Value, Vec<u8>) {
    let mut spec = SceneSpec { environment: None, ..small_spec() };
    spec.meshes.push(ceiling(Vec3::new(0.0, 2.0, 0.0), 0.3, 2));
    let mut glow = MaterialData::phong("glow", [0.0; 3], [0.0; 3], 0.0);
    glow.maps.emissive_factor = [1.0, 0.8, 0.6];
    glow.maps.emissive_strength = Some(5.0);
    spec.materials.push(glow);
    let lights = [
        LightData::point("bulb", Vec3::new(0.5, 1.5, 0.5), [1.0, 0.9, 0.8], 20.0),
        LightData {
            range: Some(4.0),
            ..LightData::spot("spot", Vec3::new(-1.0, 2.0, 0.0), Vec3::new(0.5, -1.0, 0.0), 0.2, 0.6, [1.0; 3], 30.0)
        },
        LightData::directional("sun", Vec3::new(-0.3, -1.0, -0.2), [1.0; 3], 2.0),
    ];
    let (mut json, bin) = to_gltf(&spec);
    add_lights(&mut json, &lights);
    (json, bin)
}

/// A lat-long `.hdr` map of `w`×`h` texels (flat RGBE).
fn hdr_bytes(w: u32, h: u32) -> Vec<u8> {
    let mut out = format!("#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y {h} +X {w}\n").into_bytes();
    for i in 0..w * h {
        out.extend([100 + (i % 50) as u8, 120, 140, 129]);
    }
    out
}

/// An `.exr` map of `w`×`h` texels with the given compression.
fn exr_bytes(w: usize, h: usize, compression: exr::compression::Compression) -> Vec<u8> {
    use exr::prelude::*;
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("map.exr");
    let channels = SpecificChannels::rgb(|p: Vec2<usize>| (0.5 + p.x() as f32 * 0.01, 0.25f32, 1.0 + p.y() as f32));
    let mut layer = Layer::new((w, h), LayerAttributes::named("rgb"), Encoding::FAST_LOSSLESS, channels);
    layer.encoding.compression = compression;
    Image::from_layer(layer).write().to_file(&path).expect("write exr");
    crate::read(&path)
}

/// The seeds every run starts from (the bundled files, generated ones, shared assets if present).
fn seeds() -> Vec<Seed> {
    let mut out = Vec::new();
    let sky = read(&root().join("scenes/sky.hdr"));
    for name in ["studio", "furnace"] {
        let mut s = Seed::new(name, "glb", read(&root().join(format!("scenes/{name}.glb"))));
        s.companions.push(("sky.hdr".into(), sky.clone()));
        out.push(s);
    }
    let sky_small = hdr_bytes(8, 4);
    let (json, bin) = to_gltf(&textured_spec());
    let mut textured = Seed::new("textured.glb", "glb", glb_bytes(&json, &bin));
    textured.companions.push(("sky.hdr".into(), sky_small.clone()));
    out.push(textured);
    let (json, bin) = lit_gltf();
    out.push(Seed::new("lit.glb", "glb", glb_bytes(&json, &bin)));
    let (json, bin) = to_gltf(&small_spec());
    let mut glb = Seed::new("small.glb", "glb", glb_bytes(&json, &bin));
    glb.companions.push(("sky.hdr".into(), sky_small.clone()));
    out.push(glb);
    // The same scene as text: buffer embedded as a data: URI, and in an external file.
    let mut embedded = json.clone();
    embedded["buffers"][0]["uri"] = json!(format!("data:application/octet-stream;base64,{}", base64::encode(&bin)));
    let mut s = Seed::new("small-embedded.gltf", "gltf", embedded.to_string().into_bytes());
    s.companions.push(("sky.hdr".into(), sky_small.clone()));
    out.push(s);
    let mut external = json;
    external["buffers"][0]["uri"] = json!("small.bin");
    let mut s = Seed::new("small-external.gltf", "gltf", serde_json::to_vec_pretty(&external).expect("json"));
    s.companions.push(("small.bin".into(), bin));
    s.companions.push(("sky.hdr".into(), sky_small.clone()));
    out.push(s);
    // A masked material (alpha-checker base colour texture, MASK at 0.4) on the ground, and a
    // BLEND one on the sphere: the cut-out paths of both backends, under mutation.
    let (mut json, mut bin) = to_gltf(&small_spec());
    let texels: Vec<u8> = (0..16u8).flat_map(|i| [200, 150, 100, if (i + i / 4) % 2 == 0 { 0 } else { 255 }]).collect();
    let uvs = [[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]];
    common::add_base_color_texture(&mut json, &mut bin, 1, &uvs, 1, (4, 4), &texels, true);
    common::set_alpha(&mut json, 1, "MASK", Some(0.4), 0.9);
    common::set_alpha(&mut json, 0, "BLEND", None, 0.7);
    let mut s = Seed::new("small-mask.glb", "glb", glb_bytes(&json, &bin));
    s.companions.push(("sky.hdr".into(), sky_small.clone()));
    out.push(s);
    out.push(Seed::new("sky.hdr", "hdr", sky));
    out.push(Seed::new("small.hdr", "hdr", sky_small));
    out.push(Seed::new("small-rle.hdr", "hdr", rle_hdr()));
    use exr::compression::Compression;
    for (name, c) in
        [("uncompressed", Compression::Uncompressed), ("zip", Compression::ZIP16), ("piz", Compression::PIZ)]
    {
        out.push(Seed::new(&format!("small-{name}.exr"), "exr", exr_bytes(16, 8, c)));
    }
    out.extend(asset_seeds());
    out
}

/// A map written by the `image` crate's encoder, which run-length encodes scanlines of width ≥ 8.
fn rle_hdr() -> Vec<u8> {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("rle.hdr");
    embrace::scene::procedural::write_latlong_hdr(&path, 32, 16, |d| Vec3::new(1.0 + d.y, 0.5, 0.25)).expect("hdr");
    read(&path)
}

/// Small files of `../shared/assets`, when present.
fn asset_seeds() -> Vec<Seed> {
    let mut out = Vec::new();
    let Some(assets) = common::asset("") else {
        eprintln!("note: ../shared/assets is absent; fuzzing the bundled and generated files only");
        return out;
    };
    for (rel, ext) in [
        ("models/cornell_box.glb", "glb"),
        ("models/bunny_3k.glb", "glb"),
        ("models/Duck.glb", "glb"),
        ("hdri/blender_studio_1k.exr", "exr"),
        ("hdri/tests/spot1Lux.hdr", "hdr"),
    ] {
        let p = assets.join(rel);
        if p.is_file() {
            out.push(Seed::new(rel, ext, read(&p)));
        }
    }
    let gltf = assets.join("models/Box/Box.gltf");
    let bin = assets.join("models/Box/Box0.bin");
    if gltf.is_file() && bin.is_file() {
        let mut s = Seed::new("models/Box/Box.gltf", "gltf", read(&gltf));
        s.companions.push(("Box0.bin".into(), read(&bin)));
        out.push(s);
    }
    out
}

/// Numbers that break code which trusts a file: index limits, sizes, huge and non-finite floats.
const EXTREME_JSON: &[&str] = &[
    "0",
    "-1",
    "2147483647",
    "1000000000",
    "4294967296",
    "4294967295",
    "-2147483648",
    "9007199254740993",
    "1e30",
    "-1e30",
    "3.5e38",
    "1e300",
    "1e-45",
    "\"NaN\"",
    "\"inf\"",
    "null",
];

/// Floats written into binary chunks: non-finite, huge, tiny.
const EXTREME_F32: &[f32] = &[f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 1e30, -1e30, 3.0e38, f32::MAX, 1e-40, 0.0];

/// The JSON and binary chunks of a GLB, if it parses as one.
fn split_glb(bytes: &[u8]) -> Option<(Value, Vec<u8>)> {
    let word = |at: usize| bytes.get(at..at + 4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize);
    let json_len = word(12)?;
    let json = serde_json::from_slice(bytes.get(20..20 + json_len)?).ok()?;
    let bin_at = 20 + json_len;
    let bin = match word(bin_at) {
        Some(n) => bytes.get(bin_at + 8..bin_at + 8 + n)?.to_vec(),
        None => Vec::new(),
    };
    Some((json, bin))
}

/// Paths of every number in a JSON tree (JSON pointers).
fn number_paths(v: &Value, at: String, out: &mut Vec<String>) {
    match v {
        Value::Number(_) => out.push(at),
        Value::Array(a) => a.iter().enumerate().for_each(|(i, x)| number_paths(x, format!("{at}/{i}"), out)),
        Value::Object(o) => o.iter().for_each(|(k, x)| number_paths(x, format!("{at}/{k}"), out)),
        _ => {}
    }
}

/// Writes one extreme value over 1–3 numbers of the JSON; None when the file has no JSON.
fn mutate_json(seed: &Seed, rng: &mut Pcg64) -> Option<(Vec<u8>, String)> {
    let (mut json, bin) = match seed.ext {
        "glb" => split_glb(&seed.bytes)?,
        "gltf" => (serde_json::from_slice(&seed.bytes).ok()?, Vec::new()),
        _ => return None,
    };
    let mut paths = Vec::new();
    number_paths(&json, String::new(), &mut paths);
    if paths.is_empty() {
        return None;
    }
    let mut what = Vec::new();
    for _ in 0..1 + rng.next_u32() % 3 {
        let at = &paths[rng.next_u32() as usize % paths.len()];
        let value = EXTREME_JSON[rng.next_u32() as usize % EXTREME_JSON.len()];
        if let Some(slot) = json.pointer_mut(at) {
            *slot = serde_json::from_str(value).unwrap_or(Value::Null);
        }
        what.push(format!("{at}={value}"));
    }
    let bytes = match seed.ext {
        "glb" => glb_bytes(&json, &bin),
        _ => json.to_string().into_bytes(),
    };
    Some((bytes, format!("json {}", what.join(" "))))
}

/// Writes extreme floats at 1–4 aligned places of a GLB's binary chunk.
fn mutate_bin_floats(seed: &Seed, rng: &mut Pcg64) -> Option<(Vec<u8>, String)> {
    let (json, mut bin) = split_glb(&seed.bytes).filter(|_| seed.ext == "glb")?;
    if bin.len() < 4 {
        return None;
    }
    let mut what = Vec::new();
    for _ in 0..1 + rng.next_u32() % 4 {
        let at = (rng.next_u32() as usize % (bin.len() / 4)) * 4;
        let f = EXTREME_F32[rng.next_u32() as usize % EXTREME_F32.len()];
        bin[at..at + 4].copy_from_slice(&f.to_le_bytes());
        what.push(format!("{at}={f:e}"));
    }
    Some((glb_bytes(&json, &bin), format!("bin floats {}", what.join(" "))))
}

/// Damages the header of a map: the resolution line of a `.hdr`, integers in an `.exr` header.
fn mutate_map_header(seed: &Seed, rng: &mut Pcg64) -> Option<(Vec<u8>, String)> {
    let mut b = seed.bytes.clone();
    match seed.ext {
        "hdr" => {
            let end = b.windows(2).position(|w| w == b"\n\n")? + 2;
            let line_end = end + b[end..].iter().position(|&c| c == b'\n')?;
            let n = ["0", "1", "-1", "2147483647", "4294967296", "99999999", "x", ""];
            let pick = |rng: &mut Pcg64| n[rng.next_u32() as usize % n.len()];
            let axes = ["-Y", "+Y", "-X", "+X", "Y", ""];
            let a = axes[rng.next_u32() as usize % axes.len()];
            let c = axes[rng.next_u32() as usize % axes.len()];
            let line = format!("{a} {} {c} {}", pick(rng), pick(rng));
            b.splice(end..line_end, line.bytes());
            Some((b, format!("hdr resolution '{line}'")))
        }
        "exr" => {
            let header = b.len().min(360);
            if header < 12 {
                return None;
            }
            let mut what = Vec::new();
            for _ in 0..1 + rng.next_u32() % 3 {
                let at = 8 + rng.next_u32() as usize % (header - 12);
                let v = [0u32, u32::MAX, i32::MAX as u32, i32::MIN as u32, 1_000_000_000, 65536]
                    [rng.next_u32() as usize % 6];
                b[at..at + 4].copy_from_slice(&v.to_le_bytes());
                what.push(format!("{at}={v}"));
            }
            Some((b, format!("exr header {}", what.join(" "))))
        }
        _ => None,
    }
}

/// One mutation of `seed`'s bytes, and what it did.
fn mutate(seed: &Seed, rng: &mut Pcg64) -> (Vec<u8>, String) {
    loop {
        let len = seed.bytes.len().max(1);
        let mut b = seed.bytes.clone();
        match rng.next_u32() % 8 {
            0 => {
                let flips = 1 + rng.next_u32() % 8;
                for _ in 0..flips {
                    let at = rng.next_u32() as usize % len;
                    if let Some(x) = b.get_mut(at) {
                        *x ^= 1 << (rng.next_u32() % 8);
                    }
                }
                return (b, format!("{flips} bit flips"));
            }
            1 => {
                let at = rng.next_u32() as usize % len;
                b.truncate(at);
                return (b, format!("truncated to {at} bytes"));
            }
            2 => {
                let at = rng.next_u32() as usize % len;
                let n = 1 + rng.next_u32() as usize % 256;
                let byte = [0u8, 0xff, b'9', b'-', rng.next_u32() as u8][rng.next_u32() as usize % 5];
                let end = (at + n).min(b.len());
                b[at..end].fill(byte);
                return (b, format!("run of {} × {byte:#04x} at {at}", end - at));
            }
            3 => {
                let at = rng.next_u32() as usize % len;
                let n = 1 + rng.next_u32() as usize % 512;
                let chunk = b[at..(at + n).min(b.len())].to_vec();
                let to = rng.next_u32() as usize % len;
                let to = to.min(b.len());
                b.splice(to..to, chunk.iter().copied());
                return (b, format!("{} bytes from {at} duplicated at {to}", chunk.len()));
            }
            4 | 5 => {
                if let Some(m) = mutate_json(seed, rng) {
                    return m;
                }
            }
            6 => {
                if let Some(m) = mutate_bin_floats(seed, rng) {
                    return m;
                }
            }
            _ => {
                if let Some(m) = mutate_map_header(seed, rng) {
                    return m;
                }
            }
        }
    }
}

/// The mutated file on disk, in a folder of its own with the seed's companions.
struct Case {
    name: String,
    path: PathBuf,
    _dir: tempfile::TempDir,
}

fn make_case(seed: &Seed, index: u64, run_seed: u64) -> Case {
    let mut rng = Pcg64::seed_from_u64(run_seed ^ index.wrapping_mul(0x9e37_79b9_7f4a_7c15));
    let (bytes, what) = mutate(seed, &mut rng);
    let dir = tempfile::tempdir().expect("tempdir");
    for (name, data) in &seed.companions {
        std::fs::write(dir.path().join(name), data).expect("write companion");
    }
    let path = dir.path().join(format!("case.{}", seed.ext));
    std::fs::write(&path, bytes).expect("write case");
    let name = format!("case {index} (FUZZ_SEED={run_seed}): {} with {what}", seed.name);
    Case { name, path, _dir: dir }
}

/// Ok, or an input error: anything else is a failure, described.
fn verdict<T>(r: embrace::error::Result<T>) -> Result<Option<T>, String> {
    match r {
        Ok(v) => Ok(Some(v)),
        Err(Error::Input(_)) => Ok(None),
        Err(e @ Error::Internal(_)) => Err(e.to_string()),
    }
}

/// How a case that did not fail ended: the number of renders it completed (0: refused as input).
type Renders = usize;

/// Loads, builds every compiled backend, and renders 8×8 at 1 spp, as `embrace render` would.
fn scene_case(path: &Path) -> Result<Renders, String> {
    let Some(scene) = verdict(Scene::load(path))? else { return Ok(0) };
    let _ = (scene.bounding_sphere(), scene.memory_bytes(), scene.triangle_count());
    let Some(env) = verdict(scene_environment(&scene))? else { return Ok(0) };
    let mut renders = 0;
    for &backend in accel::COMPILED {
        let Some(accel) = verdict(accel::build(&scene, backend))? else { continue };
        let Some(camera) = verdict(scene.camera(None, 1.0))? else { return Ok(renders) };
        renders += render(&scene, accel.as_ref(), &env, camera)?;
    }
    Ok(renders)
}

/// The environment `embrace render` lights the scene with when no flag names one: the scene's
/// `extras.environment` with its own values, else the uniform sky.
fn scene_environment(scene: &Scene) -> embrace::error::Result<Environment> {
    let Some(e) = &scene.environment else { return Ok(Environment::uniform(Rgb::ONE)) };
    let mapping = e.mapping.unwrap_or_default();
    Ok(Environment::load(&e.path, mapping, e.scale.unwrap_or(1.0), e.rotate_deg.unwrap_or(0.0), false)?.0)
}

fn render(
    scene: &Scene,
    accel: &dyn accel::Accel,
    env: &Environment,
    camera: embrace::scene::Camera,
) -> Result<Renders, String> {
    let settings = Settings { threads: 1, ..Settings::new(camera, 8, 8, 1) };
    let Some(integrator) = verdict(Integrator::new(scene, accel, env, settings))? else { return Ok(0) };
    let Some(out) = verdict(integrator.render(&|_, _| {}))? else { return Ok(0) };
    // Validated input never makes a ray that no backend may trace.
    if out.invalid_samples > 0 {
        return Err(format!("{} invalid samples with the {} backend", out.invalid_samples, accel.name()));
    }
    Ok(1)
}

/// Loads a map under a mapping and renders the small scene with it.
fn map_case(path: &Path, target: &Scene, mapping: Mapping, sanitize: bool) -> Result<Renders, String> {
    let Some((env, _)) = verdict(Environment::load(path, mapping, 1.0, 30.0, sanitize))? else { return Ok(0) };
    let Some(camera) = verdict(target.camera(None, 1.0))? else { return Ok(0) };
    let mut renders = 0;
    for &backend in accel::COMPILED {
        let Some(accel) = verdict(accel::build(target, backend))? else { continue };
        renders += render(target, accel.as_ref(), &env, camera)?;
    }
    Ok(renders)
}

/// Runs `f` on a thread of its own; a panic or a time-out is a failure, described.
fn guarded<T: Send + 'static>(name: &str, f: impl FnOnce() -> Result<T, String> + Send + 'static) -> Result<T, String> {
    // If the process dies of a signal, this file names the case that killed it.
    let crumb = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fuzz-last-case");
    let _ = std::fs::write(&crumb, name);
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let r = catch_unwind(AssertUnwindSafe(f)).unwrap_or_else(|p| {
            let msg = p.downcast_ref::<String>().cloned().or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()));
            Err(format!("panicked: {}", msg.unwrap_or_default()))
        });
        let _ = tx.send(r);
    });
    match rx.recv_timeout(CASE_LIMIT) {
        Ok(r) => r,
        Err(_) => Err(format!("no answer within {CASE_LIMIT:?} (a hang?)")),
    }
}

fn env_u64(name: &str, default: u64) -> u64 {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

/// Runs `cases` in-process cases over `seeds` (round robin); returns the failures and how many
/// cases rendered at least once.
fn run_in_process(seeds: &[Seed], cases: u64, run_seed: u64) -> (Vec<String>, u64) {
    let target = Arc::new(target_scene());
    let mut failures = Vec::new();
    let mut rendered = 0;
    for i in 0..cases {
        let seed = &seeds[(i % seeds.len() as u64) as usize];
        let case = make_case(seed, i, run_seed);
        let path = case.path.clone();
        let result = if seed.is_scene() {
            guarded(&case.name, move || scene_case(&path))
        } else {
            let mapping = match i % 7 {
                3 => Mapping::Angular,
                5 => Mapping::Cube,
                _ => Mapping::LatLong,
            };
            let target = Arc::clone(&target);
            guarded(&case.name, move || map_case(&path, &target, mapping, i % 2 == 0))
        };
        match result {
            Ok(renders) => rendered += (renders > 0) as u64,
            Err(e) => failures.push(format!("{}: {e}", case.name)),
        }
    }
    (failures, rendered)
}

/// The scene maps are rendered with: the small generated one, loaded once.
fn target_scene() -> Scene {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("target.glb");
    let (json, bin) = to_gltf(&SceneSpec { environment: None, ..small_spec() });
    std::fs::write(&path, glb_bytes(&json, &bin)).expect("write");
    Scene::load(&path).expect("the target scene loads")
}

/// Fails with every failure listed; also when fewer than `min_rendered` of the cases got as far
/// as a render (the mutations would then only test the parsers).
fn report((failures, rendered): (Vec<String>, u64), cases: u64, min_rendered: f64, started: Instant) {
    let secs = started.elapsed().as_secs_f64();
    eprintln!("fuzz: {cases} cases in {secs:.1} s, {rendered} rendered, {} failures", failures.len());
    assert!(failures.is_empty(), "{} of {cases} cases failed:\n{}", failures.len(), failures.join("\n"));
    assert!(rendered as f64 >= min_rendered * cases as f64, "only {rendered} of {cases} cases rendered");
}

#[test]
fn mutated_scenes_load_build_and_render_or_fail_cleanly() {
    let started = Instant::now();
    let seeds: Vec<Seed> = seeds().into_iter().filter(Seed::is_scene).collect();
    let cases = env_u64("FUZZ_SCENE_CASES", 1200);
    report(run_in_process(&seeds, cases, env_u64("FUZZ_SEED", SEED)), cases, 0.05, started);
}

#[test]
fn mutated_maps_load_and_render_or_fail_cleanly() {
    let started = Instant::now();
    let seeds: Vec<Seed> = seeds().into_iter().filter(|s| !s.is_scene()).collect();
    let cases = env_u64("FUZZ_MAP_CASES", 400);
    report(run_in_process(&seeds, cases, env_u64("FUZZ_SEED", SEED) ^ 1), cases, 0.05, started);
}

/// One CLI run: exit 0 or 2, one line on stderr when 2, no signal, within the time limit;
/// whether it exited 0.
fn cli_case(args: &[&str], cwd: &Path) -> Result<bool, String> {
    let mut child = Command::new(common::bin())
        .args(args)
        .current_dir(cwd)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot run embrace: {e}"))?;
    let started = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().map_err(|e| e.to_string())? {
            break s;
        }
        if started.elapsed() > CLI_LIMIT {
            let _ = child.kill();
            let _ = child.wait();
            return Err(format!("embrace {} ran past {CLI_LIMIT:?}", args.join(" ")));
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let mut err = String::new();
    if let Some(mut e) = child.stderr.take() {
        use std::io::Read;
        let _ = e.read_to_string(&mut err);
    }
    match status.code() {
        Some(0) => Ok(true),
        Some(2) if err.trim_end().lines().count() == 1 && err.starts_with("embrace: ") => Ok(false),
        Some(2) => Err(format!("exit 2 but stderr is not one line: {err:?}")),
        code => {
            Err(format!("embrace {}: exit {code:?} (signal: {:?}), stderr: {err}", args.join(" "), signal(&status)))
        }
    }
}

#[cfg(unix)]
fn signal(s: &std::process::ExitStatus) -> Option<i32> {
    std::os::unix::process::ExitStatusExt::signal(s)
}

#[cfg(not(unix))]
fn signal(_: &std::process::ExitStatus) -> Option<i32> {
    None
}

/// Runs `cases` mutated files through `embrace info` and `embrace render`, backends in turn;
/// returns the failures and how many renders exited 0.
fn run_cli(seeds: &[Seed], cases: u64, run_seed: u64) -> (Vec<String>, u64) {
    let scene = root().join("scenes/furnace.glb");
    let mut failures = Vec::new();
    let mut rendered = 0;
    for i in 0..cases {
        let seed = &seeds[(i % seeds.len() as u64) as usize];
        let case = make_case(seed, i, run_seed);
        let file = case.path.to_str().expect("utf-8 path");
        let cwd = case.path.parent().expect("case folder");
        let backend = accel::COMPILED[(i % accel::COMPILED.len() as u64) as usize].name();
        let small = ["--width", "8", "--height", "8", "--spp", "1", "--quiet", "--backend", &backend, "-o", "out.exr"];
        let mut runs: Vec<Vec<&str>> = Vec::new();
        if seed.is_scene() {
            runs.push(vec!["info", file]);
            runs.push([&["render", file][..], &small].concat());
        } else {
            let furnace = scene.to_str().expect("utf-8 path");
            runs.push([&["render", furnace, "--env", file, "--env-sanitize"][..], &small].concat());
        }
        for args in runs {
            match cli_case(&args, cwd) {
                Ok(ok) => rendered += (ok && args[0] == "render") as u64,
                Err(e) => failures.push(format!("{}: {e}", case.name)),
            }
        }
    }
    (failures, rendered)
}

#[test]
fn mutated_files_through_the_cli_exit_0_or_2() {
    let started = Instant::now();
    let cases = env_u64("FUZZ_CLI_CASES", 24);
    report(run_cli(&seeds(), cases, env_u64("FUZZ_SEED", SEED) ^ 2), cases, 0.0, started);
}

/// The long session of the module doc: FUZZ_CASES in-process cases (default 100000) and a
/// fiftieth as many through the CLI, from FUZZ_SEED.
#[test]
#[ignore = "long: run with FUZZ_CASES=N cargo test --release --features obvhs --test fuzz -- --ignored"]
fn long_session() {
    let started = Instant::now();
    let cases = env_u64("FUZZ_CASES", 100_000);
    let run_seed = env_u64("FUZZ_SEED", SEED);
    let all = seeds();
    let (mut failures, rendered) = run_in_process(&all, cases, run_seed);
    failures.extend(run_cli(&all, cases / 50, run_seed ^ 2).0);
    report((failures, rendered), cases, 0.05, started);
}

#[test]
fn the_masked_seed_has_cut_outs_in_every_backend() {
    let seed = seeds().into_iter().find(|s| s.name == "small-mask.glb").expect("seed");
    let dir = tempfile::tempdir().expect("tempdir");
    let path = write_case(dir.path(), &seed.name, &seed.bytes);
    for (name, bytes) in &seed.companions {
        write_case(dir.path(), name, bytes);
    }
    let scene = Scene::load(&path).expect("the masked seed loads");
    assert!(scene.cutout(0).is_some() && scene.cutout(1).is_some(), "sphere BLEND and ground MASK");
    assert!(scene.warnings.iter().any(|w| w.contains("BLEND")), "{:?}", scene.warnings);
    assert_eq!(scene_case(&path), Ok(accel::COMPILED.len()));
}

// ---- Regression tests: each failure class the first fuzzing session found (issue 12). ----

/// A GLB of `spec` whose JSON is edited by `edit` and whose binary chunk by `edit_bin`.
fn glb_with(spec: &SceneSpec, edit: impl FnOnce(&mut Value), edit_bin: impl FnOnce(&mut Vec<u8>)) -> Vec<u8> {
    let (mut json, mut bin) = to_gltf(spec);
    edit(&mut json);
    edit_bin(&mut bin);
    glb_bytes(&json, &bin)
}

fn write_case(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).expect("write");
    p
}

/// Both `embrace info` and a small render of every backend exit 0 or 2 (one line), no signal.
fn assert_cli_clean(path: &Path, what: &str) {
    let file = path.to_str().expect("utf-8 path");
    let cwd = path.parent().expect("folder");
    let mut runs = vec![vec!["info", file]];
    let backends: Vec<String> = accel::COMPILED.iter().map(|b| b.name()).collect();
    for backend in &backends {
        runs.push(vec![
            "render",
            file,
            "--width",
            "16",
            "--height",
            "16",
            "--spp",
            "1",
            "-o",
            "o.exr",
            "--backend",
            backend.as_str(),
        ]);
    }
    for args in runs {
        cli_case(&args, cwd).unwrap_or_else(|e| panic!("{what}: {e}"));
    }
}

/// The first float of accessor `accessor`'s data in the binary chunk of `to_gltf`'s output.
fn accessor_offset(json: &Value, accessor: usize) -> usize {
    let view = json["accessors"][accessor]["bufferView"].as_u64().expect("view") as usize;
    json["bufferViews"][view]["byteOffset"].as_u64().expect("offset") as usize
}

#[test]
fn regression_embree_abort_from_non_finite_or_huge_vertices() {
    // Debian's Embree asserts on a non-finite ray and aborts: non-finite normals made NaN
    // continuation rays, huge positions an infinite bounding sphere (the camera framing) and
    // hit points that overflow.
    let dir = tempfile::tempdir().expect("tempdir");
    let spec = SceneSpec { camera: None, environment: None, ..small_spec() };
    let (json, _) = to_gltf(&spec);
    let normals = accessor_offset(&json, 1);
    let positions = accessor_offset(&json, 0);
    for (name, at, value) in [
        ("nan-normal", normals, f32::NAN),
        ("inf-normal", normals + 4, f32::INFINITY),
        ("huge-position", positions, 3e38),
        ("huge-negative-position", positions + 12, -3e38),
        ("1e30-position", positions, 1e30),
        ("1e20-position", positions + 4, 1e20),
    ] {
        let bytes = glb_with(&spec, |_| {}, |bin| bin[at..at + 4].copy_from_slice(&value.to_le_bytes()));
        let path = write_case(dir.path(), &format!("{name}.glb"), &bytes);
        assert_cli_clean(&path, name);
        guarded(name, move || scene_case(&path)).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

#[test]
fn regression_gltf_json_index_out_of_range_is_an_input_error() {
    // gltf-json 1.4.1 indexes `accessors` with a primitive's POSITION before checking it
    // (mesh.rs:151): "index out of bounds: the len is 48 but the index is 2147483647".
    let dir = tempfile::tempdir().expect("tempdir");
    let spec = SceneSpec { camera: None, environment: None, ..small_spec() };
    for index in [2147483647u64, 1000000000, 4294967295, 7] {
        let bytes =
            glb_with(&spec, |j| j["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = json!(index), |_| {});
        let path = write_case(dir.path(), &format!("position-{index}.glb"), &bytes);
        let err = Scene::load(&path).err().unwrap_or_else(|| panic!("POSITION {index} loaded"));
        let msg = err.to_string();
        assert!(matches!(err, Error::Input(_)), "POSITION {index}: {msg}");
        assert!(msg.starts_with(&path.display().to_string()) && msg.contains("POSITION"), "{msg}");
        assert_cli_clean(&path, &format!("POSITION {index}"));
        for (field, value) in [("indices", index), ("material", index)] {
            let bytes = glb_with(&spec, |j| j["meshes"][0]["primitives"][0][field] = json!(value), |_| {});
            let path = write_case(dir.path(), &format!("{field}-{index}.glb"), &bytes);
            assert!(matches!(Scene::load(&path), Err(Error::Input(_))), "{field} {value}");
        }
    }
}

#[test]
fn regression_obvhs_stack_overflow_on_corrupted_data() {
    // "src/accel/obvhs.rs:263:25: index out of bounds: the len is 64 but the index is 64": a vertex
    // at 1e20 made the bounding radius overflow (1e40 > f32::MAX) and the framing camera sit at
    // +inf; the infinite ray origin turned the slab tests NaN, so unused lanes, whose child
    // reference 0 was the root, were entered and the root pushed again and again. The scene is
    // now refused at load, and the traversal itself no longer loops (see accel::obvhs's tests).
    let dir = tempfile::tempdir().expect("tempdir");
    let spec = SceneSpec { camera: None, environment: None, ..small_spec() };
    let (json, _) = to_gltf(&spec);
    let positions = accessor_offset(&json, 0);
    let bytes = glb_with(&spec, |_| {}, |bin| bin[positions..positions + 4].copy_from_slice(&1e20f32.to_le_bytes()));
    let path = write_case(dir.path(), "far-vertex.glb", &bytes);
    if accel::COMPILED.contains(&accel::Backend::Obvhs) {
        let file = path.to_str().expect("utf-8 path");
        let args =
            ["render", file, "--width", "16", "--height", "16", "--spp", "1", "-o", "o.exr", "--backend", "obvhs"];
        cli_case(&args, dir.path()).unwrap_or_else(|e| panic!("{e}"));
    }
    let msg = Scene::load(&path).err().map(|e| e.to_string()).unwrap_or_default();
    assert!(msg.contains("POSITION (accessor 0)") && msg.contains("beyond"), "{msg}");
}

#[test]
fn regression_gltf_reader_panics_are_refused_before_reading() {
    // gltf 1.4.1's reader computes `count - 1` for a sparse accessor (accessor/util.rs:337) and
    // only debug-asserts that a view's byte stride holds an element: a sparse count of 0 panicked
    // with overflow checks on (and read nothing without), a stride of 4 under VEC3 positions
    // panicked on the assertion (and read overlapping floats without). Both are refused before the
    // reader runs, the same in every profile: exit 2 with one line naming the accessor.
    let dir = tempfile::tempdir().expect("tempdir");
    let spec = SceneSpec { camera: None, environment: None, ..small_spec() };
    let sparse = json!({"count": 0, "indices": {"bufferView": 2, "componentType": 5125}, "values": {"bufferView": 0}});
    let cases = [
        ("sparse-count-0.glb", glb_with(&spec, |j| j["accessors"][0]["sparse"] = sparse, |_| {}), "sparse count 0"),
        (
            "stride-4.glb",
            glb_with(
                &spec,
                |j| {
                    let view = j["accessors"][0]["bufferView"].as_u64().expect("view") as usize;
                    j["bufferViews"][view]["byteStride"] = json!(4);
                },
                |_| {},
            ),
            "byte stride 4, less than the element size 12",
        ),
    ];
    for (name, bytes, what) in cases {
        let path = write_case(dir.path(), name, &bytes);
        let err = Scene::load(&path).expect_err("must refuse");
        assert!(matches!(err, Error::Input(_)), "{name}: {err}");
        assert!(err.to_string().contains("POSITION (accessor 0)") && err.to_string().contains(what), "{name}: {err}");
        let out = Command::new(common::bin()).args(["info", path.to_str().expect("utf-8")]).output().expect("run");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
        assert_eq!(stderr.trim_end().lines().count(), 1, "{name}: {stderr}");
        let named = stderr.starts_with(&format!("embrace: {}: ", path.display()));
        assert!(named && stderr.contains(what) && !stderr.contains("internal"), "{name}: {stderr}");
    }
}

/// What the loader refuses (README "Bad input"), one case each: exit 2 naming the accessor or node.
#[test]
fn loader_refusals_name_the_accessor_or_node() {
    let dir = tempfile::tempdir().expect("tempdir");
    let spec = SceneSpec { environment: None, ..small_spec() };
    let (json, _) = to_gltf(&spec);
    let (positions, normals) = (accessor_offset(&json, 0), accessor_offset(&json, 1));
    let float_at =
        |at: usize, value: f32| move |bin: &mut Vec<u8>| bin[at..at + 4].copy_from_slice(&value.to_le_bytes());
    type Edit = Box<dyn Fn(&mut Value)>;
    let json_case = |name: &'static str, edit: Edit, what: &'static str| (name, glb_with(&spec, edit, |_| {}), what);
    let cases = [
        (
            "nan-position",
            glb_with(&spec, |_| {}, float_at(positions + 4, f32::NAN)),
            "POSITION (accessor 0): element 0 is not finite",
        ),
        (
            "inf-normal",
            glb_with(&spec, |_| {}, float_at(normals, f32::INFINITY)),
            "NORMAL (accessor 1): element 0 is not finite",
        ),
        json_case(
            "vec2-positions",
            Box::new(|j| j["accessors"][0]["type"] = json!("VEC2")),
            "POSITION (accessor 0): is Vec2 of F32, expected Vec3",
        ),
        json_case(
            "past-the-view",
            Box::new(|j| j["accessors"][1]["byteOffset"] = json!(4)),
            "NORMAL (accessor 1): 35 elements run past the end of buffer view 1",
        ),
        json_case(
            "infinite-scale",
            Box::new(|j| j["nodes"][0]["scale"] = json!([1e39, 1, 1])),
            "node 0 \"mesh0\" has a non-finite transform",
        ),
        json_case("far-vertex", Box::new(|j| j["nodes"][1]["scale"] = json!([1e13, 1, 1])), "beyond ±1e12"),
        json_case(
            "node-twice",
            Box::new(|j| j["nodes"][1]["children"] = json!([0])),
            "node 0 \"mesh0\" is reached twice",
        ),
        json_case(
            "flat-camera",
            Box::new(|j| j["nodes"][2]["scale"] = json!([1, 0, 1])),
            "(camera 0): the camera's transform is singular",
        ),
        json_case(
            "wide-camera",
            Box::new(|j| j["cameras"][0]["perspective"]["yfov"] = json!(3.5)),
            "(camera 0): yfov 3.5 is not in (0, π)",
        ),
        json_case(
            "far-camera",
            Box::new(|j| j["nodes"][2]["translation"] = json!([2e12, 0, 0])),
            "(camera 0): position",
        ),
    ];
    for (name, bytes, what) in cases {
        let path = write_case(dir.path(), &format!("{name}.glb"), &bytes);
        let err = Scene::load(&path).err().unwrap_or_else(|| panic!("{name} loaded"));
        let msg = err.to_string();
        assert!(matches!(err, Error::Input(_)), "{name}: {msg}");
        assert!(msg.starts_with(&format!("{}: ", path.display())) && msg.contains(what), "{name}: {msg}");
    }
}

#[test]
fn dependency_panics_while_loading_are_input_errors() {
    // The long session (FUZZ_CASES=20000 FUZZ_SEED=1) found gltf 1.4.1's import panicking on an
    // image in a buffer view beyond its buffer (import.rs:196, slicing) and on an image in a
    // buffer view without a mimeType (image.rs:128, unwrap), in every build profile. They are
    // caught where the file is read: exit 2 with one line that names the file and where the
    // library gave up, never "internal error" or a panic's 101.
    let dir = tempfile::tempdir().expect("tempdir");
    let spec = SceneSpec { camera: None, environment: None, ..small_spec() };
    let image_in = |view: Value, image: Value| {
        move |j: &mut Value| {
            let views = j["bufferViews"].as_array_mut().expect("views");
            views.push(view);
            let mut image = image;
            image["bufferView"] = json!(views.len() - 1);
            j["images"] = json!([image]);
        }
    };
    let cases = [
        (
            "image-beyond-buffer.glb",
            glb_with(
                &spec,
                image_in(
                    json!({"buffer": 0, "byteOffset": 4294967295u64, "byteLength": 16}),
                    json!({"mimeType": "image/png"}),
                ),
                |_| {},
            ),
            "out of range for slice",
            "gltf-1.4.1/src/import.rs",
        ),
        (
            "image-without-mime-type.glb",
            glb_with(&spec, image_in(json!({"buffer": 0, "byteLength": 16}), json!({})), |_| {}),
            "called `Option::unwrap()` on a `None` value",
            "gltf-1.4.1/src/image.rs",
        ),
    ];
    for (name, bytes, what, at) in cases {
        let path = write_case(dir.path(), name, &bytes);
        let err = Scene::load(&path).expect_err("must refuse");
        assert!(matches!(err, Error::Input(_)), "{name}: {err}");
        let msg = err.to_string();
        assert!(msg.contains("invalid glTF: ") && msg.contains(what), "{name}: {msg}");
        let out = Command::new(common::bin()).args(["info", path.to_str().expect("utf-8")]).output().expect("run");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
        assert_eq!(stderr.trim_end().lines().count(), 1, "{name}: {stderr}");
        // The CLI's hook records where it happened, crate-relative (no home folder).
        let named =
            stderr.starts_with(&format!("embrace: {}: invalid glTF: ", path.display())) && stderr.contains(what);
        assert!(named && stderr.contains(&format!("(at {at}:")) && !stderr.contains("internal"), "{name}: {stderr}");
    }
}

/// The integrator's own guard, for scenes that did not come through the loader: a ray that no
/// backend may trace (beyond Embree's ±1.844e18) ends its path and counts as an invalid sample,
/// with every backend, and never reaches Embree (whose Debian build would abort the process).
#[test]
fn rays_no_backend_may_trace_end_their_paths_as_invalid_samples() {
    let dir = tempfile::tempdir().expect("tempdir");
    let spec = SceneSpec {
        // Wide enough that every camera ray hits it.
        meshes: vec![ground(Vec3::ZERO, 100.0, 0)],
        materials: vec![MaterialData::phong("white", [0.5; 3], [0.0; 3], 1.0)],
        camera: Some((Vec3::new(0.0, 2.0, 2.0), Vec3::ZERO, 40.0)),
        environment: None,
    };
    let path = write_case(dir.path(), "plane.glb", &glb_with(&spec, |_| {}, |_| {}));
    let near = Scene::load(&path).expect("plane");
    // Bounds of ±1e30 (a far vertex the loader would refuse): the ray offset, 5e-5 of the scene's
    // radius, puts every shadow and continuation ray's origin beyond the limit.
    let mut far = Scene::load(&path).expect("plane");
    far.bounds = (Vec3::splat(-1e30), Vec3::splat(1e30));
    let camera = near.camera(None, 1.0).expect("camera");
    let far_camera = embrace::scene::Camera { position: Vec3::new(1e19, 0.0, 0.0), ..camera };
    let env = Environment::uniform(Rgb::ONE);
    for &backend in accel::COMPILED {
        for (what, scene, camera) in [("a huge scene", &far, camera), ("a far camera", &near, far_camera)] {
            let acc = accel::build(scene, backend).expect("build");
            let settings = Settings { threads: 1, ..Settings::new(camera, 8, 8, 2) };
            let out = Integrator::new(scene, acc.as_ref(), &env, settings).expect("integrator");
            let out = out.render(&|_, _| {}).expect("render");
            assert_eq!(out.invalid_samples, 8 * 8 * 2, "{what}, {backend}");
            assert!(
                out.film.pixels.iter().all(|p| *p == Rgb::ZERO),
                "{what}, {backend}: invalid samples count as black"
            );
        }
        // The same scene where rays stay inside the limit renders without one.
        let acc = accel::build(&near, backend).expect("build");
        let out = Integrator::new(&near, acc.as_ref(), &env, Settings { threads: 1, ..Settings::new(camera, 8, 8, 2) })
            .expect("integrator")
            .render(&|_, _| {})
            .expect("render");
        assert_eq!(out.invalid_samples, 0, "{backend}");
        assert!(out.film.pixels.iter().any(|p| *p != Rgb::ZERO), "{backend}");
    }
}
