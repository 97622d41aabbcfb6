//! The command line as scripts see it: exit codes, one-line errors, no partial outputs, and
//! bit-identical output for any thread count.

mod common;

use std::path::Path;
use std::process::{Command, Output};

fn run(args: &[&str], cwd: &Path) -> Output {
    Command::new(common::bin()).args(args).current_dir(cwd).output().expect("run embrace")
}

/// Asserts exit 2, exactly one line on stderr, no panic text, and no file left in `cwd` except
/// those listed in `keep`.
fn assert_input_error(out: &Output, cwd: &Path, keep: &[&str], what: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{what}: exit {:?}, stderr: {err}", out.status.code());
    assert_eq!(err.trim_end().lines().count(), 1, "{what}: stderr should be one line: {err:?}");
    assert!(!err.contains("panicked"), "{what}: {err}");
    let left: Vec<String> = std::fs::read_dir(cwd)
        .expect("read_dir")
        .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
        .filter(|n| !keep.contains(&n.as_str()))
        .collect();
    assert!(left.is_empty(), "{what}: left files behind: {left:?}");
}

#[test]
fn threads_one_and_two_give_identical_images() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/studio.glb");
    let scene = scene.to_str().expect("utf-8 path");
    let mut files = Vec::new();
    for t in ["1", "2"] {
        let out_name = format!("t{t}.exr");
        let o = run(
            &[
                "render",
                scene,
                "-o",
                &out_name,
                // Two 64-wide EXR tiles: their order in the file must not depend on the threads.
                "--width",
                "72",
                "--height",
                "24",
                "--spp",
                "4",
                "--threads",
                t,
                "--quiet",
            ],
            dir.path(),
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        files.push(dir.path().join(out_name));
    }
    common::assert_same_image(&files[0], &files[1], "--threads 1 and --threads 2");
}

#[test]
fn render_writes_exr_png_stats_and_variance() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = common::furnace_sphere(dir.path(), 0.5);
    let o = run(
        &[
            "render",
            scene.to_str().expect("utf-8"),
            "--width",
            "16",
            "--height",
            "16",
            "--spp",
            "2",
            "--png",
            "p.png",
            "--stats",
            "s.json",
            "--variance",
            "v.exr",
            "--quiet",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["furnace.exr", "p.png", "s.json", "v.exr"] {
        assert!(dir.path().join(f).is_file(), "{f} missing");
    }
    let stats: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("s.json")).expect("read")).expect("json");
    for key in [
        "backend",
        "embree_version",
        "width",
        "height",
        "spp",
        "strategy",
        "sampler",
        "seconds_total",
        "seconds_build",
        "seconds_render",
        "rays_traced",
        "rays_per_second",
        "triangles",
        "threads",
    ] {
        assert!(stats.get(key).is_some(), "stats lack {key}");
    }
    assert_eq!(stats["width"], 16);
    assert_eq!(stats["spp"], 2);
    let (w, h, px) = embrace::film::read_exr(&dir.path().join("furnace.exr")).expect("read exr");
    assert_eq!((w, h), (16, 16));
    assert_eq!(px[0], embrace::Rgb::ONE, "corner pixel sees the furnace");
}

#[test]
fn light_samples_add_shadow_rays_at_first_hits_and_show_in_the_stats() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = common::furnace_sphere(dir.path(), 0.5);
    // `env` draws light samples from the uniform sky too (compensated `mis` has none to draw there).
    let stats = |k: &str| -> serde_json::Value {
        let o = run(
            &[
                "render",
                scene.to_str().expect("utf-8"),
                "--width",
                "16",
                "--height",
                "16",
                "--spp",
                "4",
                "--strategy",
                "env",
                "--light-samples",
                k,
                "--stats",
                "s.json",
                "-o",
                "o.exr",
                "--quiet",
            ],
            dir.path(),
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice(&std::fs::read(dir.path().join("s.json")).expect("read")).expect("json")
    };
    let (one, three) = (stats("1"), stats("3"));
    assert_eq!((one["light_samples"].as_u64(), three["light_samples"].as_u64()), (Some(1), Some(3)));
    let shadow = |s: &serde_json::Value| s["rays_shadow"].as_u64().expect("rays_shadow");
    // Two more shadow rays at each first hit that sees the sky, none at later hits.
    let camera = one["rays_camera"].as_u64().expect("rays_camera");
    assert!(shadow(&three) > shadow(&one) && shadow(&three) <= shadow(&one) + 2 * camera);
}

#[test]
fn bad_input_exits_2_with_one_line_and_no_output() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let good = common::furnace_sphere(d, 0.5);
    let good_s = good.to_str().expect("utf-8").to_owned();
    std::fs::write(d.join("notgltf.gltf"), b"this is not json").expect("write");
    let bytes = std::fs::read(&good).expect("read");
    std::fs::write(d.join("truncated.glb"), &bytes[..bytes.len() / 2]).expect("write");
    std::fs::write(d.join("empty.gltf"), br#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[]}]}"#)
        .expect("write");
    std::fs::write(
        d.join("points.gltf"),
        br#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],
            "meshes":[{"primitives":[{"attributes":{"POSITION":0},"mode":0}]}],
            "buffers":[{"byteLength":12,"uri":"data:application/octet-stream;base64,AAAAAAAAAAAAAAAA"}],
            "bufferViews":[{"buffer":0,"byteLength":12}],
            "accessors":[{"bufferView":0,"componentType":5126,"count":1,"type":"VEC3","min":[0,0,0],"max":[0,0,0]}]}"#,
    )
    .expect("write");
    std::fs::write(
        d.join("badbuffer.gltf"),
        br#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],
            "meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],
            "buffers":[{"byteLength":36,"uri":"data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAA"}],
            "bufferViews":[{"buffer":5,"byteLength":36}],
            "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[0,0,0]}]}"#,
    )
    .expect("write");
    std::fs::write(
        d.join("negscale.gltf"),
        br#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],"nodes":[{"mesh":0}],
            "extras":{"environment":{"uri":"sky.hdr","scale":-1}},
            "meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],
            "buffers":[{"byteLength":36,"uri":"data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAIA/AAAAAAAAAAA="}],
            "bufferViews":[{"buffer":0,"byteLength":36}],
            "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}]}"#,
    )
    .expect("write");
    std::fs::create_dir(d.join("folder")).expect("mkdir");
    let keep = [
        "furnace.glb",
        "notgltf.gltf",
        "truncated.glb",
        "empty.gltf",
        "points.gltf",
        "badbuffer.gltf",
        "negscale.gltf",
        "folder",
    ];
    let small = |extra: &[&str]| -> Vec<String> {
        let args = ["render", &good_s, "--width", "8", "--height", "8", "--spp", "1"];
        args.iter().chain(extra).map(|s| s.to_string()).collect()
    };
    let render = |scene: &str| vec!["render".to_string(), scene.to_string()];
    // (arguments, what is wrong, what the one line must name).
    let cases: Vec<(Vec<String>, &str, &str)> = vec![
        (render("missing.glb"), "missing file", "missing.glb"),
        (render("notgltf.gltf"), "not glTF", "notgltf.gltf"),
        (render("truncated.glb"), "truncated glb", "truncated.glb"),
        (render("empty.gltf"), "no triangles", "empty.gltf"),
        (render("points.gltf"), "points primitive", "points.gltf"),
        (render("badbuffer.gltf"), "buffer index out of range", "badbuffer.gltf"),
        (render("negscale.gltf"), "negative extras.environment.scale", "negscale.gltf"),
        (vec!["info".into(), "truncated.glb".into()], "info on truncated glb", "truncated.glb"),
        (small(&["--spp", "0"]), "--spp 0", "--spp"),
        (small(&["--light-samples", "0"]), "--light-samples 0", "--light-samples"),
        (small(&["--light-samples", "65"]), "--light-samples 65", "--light-samples"),
        (small(&["--edge-rays", "0"]), "--edge-rays 0", "--edge-rays"),
        (small(&["--edge-rays", "65"]), "--edge-rays 65", "--edge-rays"),
        (small(&["--light-samples", "many"]), "--light-samples many", "--light-samples"),
        (
            vec!["bench".into(), good_s.clone(), "--light-samples".into(), "auto".into()],
            "bench measures one method",
            "--light-samples",
        ),
        (small(&["--frobnicate"]), "unknown flag", "--frobnicate"),
        (small(&["-o", "/nonexistent-dir/x.exr"]), "unwritable output", "/nonexistent-dir/x.exr"),
        (small(&["--backend", "optix"]), "unknown backend", "optix"),
        (small(&["--width", "100000", "--height", "100000"]), "image too large", "--width"),
        (small(&["--env-scale", "-1"]), "--env-scale -1 without a map", "--env-scale"),
        (small(&["-o", "folder"]), "output is a folder", "folder"),
        (small(&["-o", "x.exr", "--png", "folder"]), "a later output fails: the EXR is not left behind", "folder"),
        (small(&["-o", "x.exr", "--stats", "x.exr"]), "two outputs named alike", "x.exr"),
        (vec!["render".into()], "no scene", "<SCENE>"),
    ];
    for (args, what, names) in cases {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = run(&a, d);
        assert_input_error(&out, d, &keep, what);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(names), "{what}: the message should name {names}: {err}");
    }
}

#[cfg(not(feature = "embree"))]
#[test]
fn asking_for_an_uncompiled_backend_names_the_feature() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = common::furnace_sphere(dir.path(), 0.5);
    let out = run(&["render", scene.to_str().expect("utf-8"), "--backend", "embree"], dir.path());
    assert_input_error(&out, dir.path(), &["furnace.glb"], "uncompiled backend");
    assert!(String::from_utf8_lossy(&out.stderr).contains("feature"));
}

#[test]
fn info_reports_the_scene() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = common::furnace_sphere(dir.path(), 0.5);
    let out = run(&["info", scene.to_str().expect("utf-8"), "--json"], dir.path());
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["triangles"], 24 * 48 * 2 - 2 * 48);
    assert!(v["scene_bytes"].as_u64().unwrap_or(0) > 0);
    assert_eq!(v["camera"], serde_json::Value::Null);
}

/// `embrace render --help | head -1` and `info --json | head -1`: a reader that closed the pipe
/// has what it wanted, so the write's broken pipe is success (exit 0), not an internal error.
/// The read end is closed before the child starts, so every write fails with EPIPE: the test
/// does not depend on a race with the reader.
#[test]
fn a_closed_stdout_pipe_is_not_an_error() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = common::furnace_sphere(dir.path(), 0.5);
    let scene = scene.to_str().expect("utf-8");
    for args in [&["render", "--help"][..], &["--help"], &["--version"], &["info", scene, "--json"], &["info", scene]] {
        let (reader, writer) = std::io::pipe().expect("pipe");
        drop(reader);
        let out = Command::new(common::bin())
            .args(args)
            .current_dir(dir.path())
            .stdout(writer)
            .stderr(std::process::Stdio::piped())
            .output()
            .expect("run embrace");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(0), "{args:?}: exit {:?}, stderr: {err}", out.status.code());
        assert!(err.is_empty(), "{args:?}: {err}");
    }
}

fn write_hdr(path: &Path, w: u32, h: u32, texel: impl Fn(u32, u32) -> [f32; 3]) {
    // A flat (uncompressed) Radiance file with RGBE texels; NaN and negative values are written
    // with exponent bits that decode to them only through our own encoder below.
    use std::io::Write;
    let mut f = std::fs::File::create(path).expect("create");
    write!(f, "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y {h} +X {w}\n").expect("header");
    for y in 0..h {
        for x in 0..w {
            let c = texel(x, y);
            let m = c[0].max(c[1]).max(c[2]);
            let bytes = if m < 1e-32 {
                [0, 0, 0, 0]
            } else {
                let e = m.log2().floor() as i32 + 1;
                let s = 256.0 / 2f32.powi(e);
                [(c[0] * s) as u8, (c[1] * s) as u8, (c[2] * s) as u8, (e + 128) as u8]
            };
            f.write_all(&bytes).expect("texel");
        }
    }
}

#[test]
fn bad_environment_maps_exit_2_naming_the_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let scene = common::furnace_sphere(d, 0.5);
    let scene = scene.to_str().expect("utf-8").to_owned();
    std::fs::write(d.join("empty.hdr"), b"").expect("write");
    write_hdr(&d.join("ok.hdr"), 16, 8, |_, _| [1.0, 1.0, 1.0]);
    let full = std::fs::read(d.join("ok.hdr")).expect("read");
    std::fs::write(d.join("truncated.hdr"), &full[..full.len() - 100]).expect("write");
    std::fs::write(d.join("zero.hdr"), b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 0 +X 0\n").expect("write");
    write_hdr(&d.join("cube.hdr"), 16, 8, |_, _| [1.0, 1.0, 1.0]);
    // An EXR with a luminance channel only.
    {
        use exr::prelude::*;
        let ch = AnyChannel::new("Y", FlatSamples::F32(vec![1.0f32; 16]));
        let layer = Layer::new(
            (4, 4),
            LayerAttributes::named("y"),
            Encoding::FAST_LOSSLESS,
            AnyChannels::sort(SmallVec::from_vec(vec![ch])),
        );
        Image::from_layer(layer).write().to_file(d.join("lum.exr")).expect("write exr");
    }
    // An EXR with NaN texels: 3 of 16.
    embrace::film::write_exr(
        &d.join("nan.exr"),
        4,
        4,
        &(0..16)
            .map(|i| if i % 5 == 0 && i > 0 { embrace::Rgb::splat(f32::NAN) } else { embrace::Rgb::ONE })
            .collect::<Vec<_>>(),
    )
    .expect("write nan exr");
    let keep = ["furnace.glb", "empty.hdr", "ok.hdr", "truncated.hdr", "zero.hdr", "cube.hdr", "lum.exr", "nan.exr"];
    for (env, extra, what) in [
        ("empty.hdr", None, "empty file"),
        ("truncated.hdr", None, "truncated .hdr"),
        ("lum.exr", None, "EXR without RGB"),
        ("zero.hdr", None, "0×0 map"),
        ("cube.hdr", Some("cube"), "cube not 4:3"),
        ("nan.exr", None, "NaN texels"),
        ("missing.hdr", None, "missing map"),
    ] {
        let mut args = vec!["render", scene.as_str(), "--env", env, "--width", "8", "--height", "8", "--spp", "1"];
        if let Some(m) = extra {
            args.extend(["--env-mapping", m]);
        }
        let out = run(&args, d);
        assert_input_error(&out, d, &keep, what);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(env), "{what}: message should name {env}: {err}");
    }
    // --env-sanitize renders the NaN map and says how many texels it zeroed.
    let out = run(
        &["render", &scene, "--env", "nan.exr", "--env-sanitize", "--width", "8", "--height", "8", "--spp", "1"],
        d,
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("zeroed 3 texel"), "{err}");
    assert!(d.join("furnace.exr").is_file());
}

#[test]
fn bench_reports_every_backend_rate_and_ratio() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/studio.glb");
    let args =
        ["bench", scene.to_str().expect("utf-8"), "--side", "16", "--repeats", "1", "--image", "8", "--spp", "1"];
    let out = run(&[&args[..], &["--json"]].concat(), dir.path());
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).expect("bench --json is JSON");
    let s = &report["scenes"][0];
    assert!(s["scene_bytes_per_triangle"].as_f64().is_some_and(|b| b > 12.0 && b <= 48.0), "{s}");
    let backends = s["backends"].as_array().expect("backends");
    assert_eq!(backends.len(), embrace::accel::COMPILED.len());
    for b in backends {
        let runs = b["runs"].as_array().expect("runs");
        assert_eq!(runs.iter().map(|r| r["threads"].as_u64()).collect::<Vec<_>>(), [Some(1), Some(2)]);
        for r in runs {
            for key in ["camera_mrays", "camera_packet_mrays", "bounce_mrays", "shadow_mrays", "integrator_mrays"] {
                assert!(r[key].as_f64().is_some_and(|v| v > 0.0 && v.is_finite()), "{key}: {r}");
            }
            let f = r["integrator_fraction_of_raw"].as_f64().expect("fraction");
            assert!(f > 0.0 && f.is_finite(), "{r}");
        }
    }
    assert!(report["peak_rss_bytes"].as_f64().is_some_and(|b| b > 0.0));
    assert_eq!((report["strategy"].as_str(), report["sampler"].as_str()), (Some("mis"), Some("sobol")));
    // The table names the integrator's setting, here the cheapest one (the floor of the fraction),
    // and states the thread and backend ratios the performance targets are written in.
    let cheap = ["--uniform-env", "--strategy", "bsdf", "--sampler", "random"];
    let out = run(&[&args[..], &cheap].concat(), dir.path());
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(table.starts_with("integrator: bsdf/random, depth 8, 8x8 at 1 spp, under the uniform sky\n"), "{table}");
    assert!(table.contains("2 threads / 1: camera"), "{table}");
    if embrace::accel::COMPILED.len() > 1 {
        assert!(table.contains("obvhs / embree at 1 thread(s): camera"), "{table}");
    }
    // A map and the uniform sky at once is a usage error.
    let out = run(&[&args[..], &["--uniform-env", "--env", "sky.hdr"]].concat(), dir.path());
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
}
