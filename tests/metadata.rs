//! The `embrace.*` header attributes of the EXR images render and merge write, and `embrace info
//! IMAGE.exr` (SPEC section 8): every attribute with its value, printed as text and JSON; runs
//! that differ only in threads differ only in command and seconds; a merge carries its parts'
//! identity; an EXR without them and a broken one.

mod common;

use std::path::Path;
use std::process::{Command, Output};

use embrace::film::metadata::{read_header, Value};
use embrace::partial::Partial;

fn run(args: &[&str], cwd: &Path) -> Output {
    Command::new(common::bin()).args(args).current_dir(cwd).output().expect("run embrace")
}

fn ok(o: &Output, what: &str) {
    assert!(o.status.success(), "{what}: exit {:?}: {}", o.status.code(), String::from_utf8_lossy(&o.stderr));
}

fn studio() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/studio.glb").to_string_lossy().into_owned()
}

const ALL: [&str; 13] = [
    "embrace.backend",
    "embrace.command",
    "embrace.embree_version",
    "embrace.environment",
    "embrace.environment_blake3",
    "embrace.sampler",
    "embrace.scene",
    "embrace.scene_blake3",
    "embrace.seconds",
    "embrace.seed",
    "embrace.spp",
    "embrace.strategy",
    "embrace.version",
];

fn text(v: Option<&Value>) -> String {
    match v {
        Some(Value::Text(s)) => s.clone(),
        other => panic!("not a text attribute: {other:?}"),
    }
}

fn float(v: Option<&Value>) -> f32 {
    match v {
        Some(Value::Float(f)) => *f,
        other => panic!("not a float attribute: {other:?}"),
    }
}

#[test]
fn a_render_names_what_it_was_made_from_and_info_prints_it() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let scene = studio();
    let args = [
        "render",
        &scene,
        "--width",
        "16",
        "--height",
        "12",
        "--spp",
        "6",
        "--seed",
        "5",
        "--sampler",
        "halton",
        "--strategy",
        "env",
        "--backend",
        "obvhs",
        "-o",
        "a.exr",
        "--partial",
        "a.part",
        "--stats",
        "a.json",
        "--quiet",
    ];
    ok(&run(&args, d), "render");
    let h = read_header(&d.join("a.exr")).expect("header");
    let m = &h.metadata;
    let names: Vec<&str> = m.0.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ALL, "exactly the contract's attributes, sorted");
    let id = Partial::read(&d.join("a.part")).expect("part").header.identity;
    let env = id.environment.as_ref().expect("the scene names sky.hdr");
    let stats: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("a.json")).expect("stats")).expect("json");
    assert_eq!(text(m.get("embrace.version")), env!("CARGO_PKG_VERSION"));
    assert_eq!(text(m.get("embrace.scene")), scene);
    assert_eq!(text(m.get("embrace.scene_blake3")), id.scene.blake3);
    assert_eq!(id.scene.blake3.len(), 64);
    assert_eq!(text(m.get("embrace.environment")), env.file);
    assert!(env.file.ends_with("sky.hdr"), "{}", env.file);
    assert_eq!(text(m.get("embrace.environment_blake3")), env.blake3);
    assert_eq!(text(m.get("embrace.backend")), "obvhs");
    assert_eq!(text(m.get("embrace.embree_version")), "none");
    assert_eq!(text(m.get("embrace.sampler")), "halton");
    assert_eq!(text(m.get("embrace.strategy")), "env");
    assert_eq!(text(m.get("embrace.seed")), "5");
    assert_eq!(float(m.get("embrace.spp")), 6.0);
    assert_eq!(stats["spp"], 6);
    let seconds = float(m.get("embrace.seconds"));
    assert!(seconds > 0.0 && f64::from(seconds) <= stats["seconds_total"].as_f64().expect("seconds"), "{seconds}");
    let command = text(m.get("embrace.command"));
    assert!(command.ends_with(&args[1..].join(" ")), "{command}");
    assert_eq!(command, stats["command"]);

    // Text: one "name  value" line each, sorted, after the size and the channels.
    let o = run(&["info", "a.exr"], d);
    ok(&o, "info");
    let out = String::from_utf8_lossy(&o.stdout);
    let lines: Vec<&str> = out.lines().collect();
    assert!(lines[1].starts_with("size") && lines[1].ends_with("16×12"), "{out}");
    assert!(lines[2].starts_with("channels") && lines[2].ends_with("A, B, G, R"), "{out}");
    let shown: Vec<&str> = lines[3..].iter().map(|l| l.split_whitespace().next().unwrap_or("")).collect();
    assert_eq!(shown, ALL, "{out}");
    for (name, value) in &m.0 {
        let line = lines.iter().find(|l| l.starts_with(name.as_str())).expect("line");
        assert_eq!(line[name.len()..].trim(), value.to_string(), "{line}");
    }
    // JSON: the same values, floats as numbers.
    let o = run(&["info", "a.exr", "--json"], d);
    ok(&o, "info --json");
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert_eq!((v["width"].as_u64(), v["height"].as_u64()), (Some(16), Some(12)));
    assert_eq!(v["channels"], serde_json::json!(["A", "B", "G", "R"]));
    let a = v["attributes"].as_object().expect("attributes");
    assert_eq!(a.keys().map(String::as_str).collect::<Vec<_>>(), ALL);
    assert_eq!(a["embrace.scene_blake3"], id.scene.blake3.as_str());
    assert_eq!(a["embrace.spp"], 6.0);
    assert_eq!(a["embrace.seed"], "5");
}

#[test]
fn renders_that_differ_in_threads_differ_only_in_command_and_seconds() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let scene = studio();
    for t in ["1", "2"] {
        let out = format!("t{t}.exr");
        let args = ["render", &scene, "--width", "72", "--height", "20", "--spp", "3", "--threads", t, "-o", &out];
        ok(&run(&[&args[..], &["--quiet"]].concat(), d), "render");
    }
    let (a, b) = (read_header(&d.join("t1.exr")).expect("t1"), read_header(&d.join("t2.exr")).expect("t2"));
    let differ: Vec<&str> = a
        .metadata
        .0
        .iter()
        .filter(|(n, v)| b.metadata.get(n) != Some(v))
        .map(|(n, _)| n.as_str())
        .filter(|n| *n != "embrace.seconds") // equal only by chance
        .collect();
    assert_eq!(differ, ["embrace.command"]);
    assert_eq!(a.metadata.0.len(), b.metadata.0.len());
    common::assert_same_image(&d.join("t1.exr"), &d.join("t2.exr"), "--threads 1 and 2");
}

#[test]
fn a_merge_carries_its_parts_identity_and_an_adaptive_render_its_mean() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let scene = studio();
    let base = ["render", &scene, "--width", "20", "--height", "12", "--uniform-env", "--env-scale", "0.5", "--quiet"];
    ok(&run(&[&base[..], &["--spp", "8", "-o", "full.exr"]].concat(), d), "full");
    ok(&run(&[&base[..], &["--samples", "0..3", "--partial", "a.part"]].concat(), d), "part a");
    ok(&run(&[&base[..], &["--samples", "3..8", "--partial", "b.part"]].concat(), d), "part b");
    ok(&run(&["merge", "a.part", "b.part", "-o", "m.exr", "--quiet"], d), "merge");
    let id = Partial::read(&d.join("a.part")).expect("a").header.identity;
    let m = read_header(&d.join("m.exr")).expect("merged").metadata;
    assert_eq!(text(m.get("embrace.scene_blake3")), id.scene.blake3);
    assert_eq!(text(m.get("embrace.scene")), id.scene.file);
    assert_eq!(text(m.get("embrace.version")), id.embrace);
    assert_eq!(text(m.get("embrace.environment")), "none (uniform sky of radiance 0.5)");
    assert_eq!(text(m.get("embrace.environment_blake3")), "");
    assert_eq!(float(m.get("embrace.spp")), 8.0);
    assert!(text(m.get("embrace.command")).contains("merge a.part b.part"));
    common::assert_same_image(&d.join("full.exr"), &d.join("m.exr"), "merge of 0..3 and 3..8 against --spp 8");

    let adaptive = [&base[..], &["--spp", "64", "--noise-threshold", "0.2", "-o", "ad.exr"]].concat();
    ok(&run(&adaptive, d), "adaptive");
    let m = read_header(&d.join("ad.exr")).expect("adaptive").metadata;
    let (mean, spp) = (float(m.get("embrace.mean_spp")), float(m.get("embrace.spp")));
    assert!(mean > 0.0 && mean <= spp && spp <= 64.0, "mean {mean}, spp {spp}");
    assert!(read_header(&d.join("full.exr")).expect("full").metadata.get("embrace.mean_spp").is_none());
    // The comparison the other tests rely on tells other pixels apart.
    assert!(!common::same_image(&d.join("full.exr"), &d.join("ad.exr")));
}

#[test]
fn an_exr_without_attributes_says_so_and_a_broken_one_is_exit_2() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    embrace::film::write_exr(&d.join("plain.exr"), 2, 1, &[embrace::Rgb::splat(1.0); 2]).expect("write");
    let o = run(&["info", "plain.exr"], d);
    ok(&o, "info plain.exr");
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("no embrace.* attributes") && out.contains("2×1"), "{out}");
    let o = run(&["info", "plain.exr", "--json"], d);
    ok(&o, "info plain.exr --json");
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert_eq!(v["attributes"], serde_json::json!({}));

    std::fs::write(d.join("broken.exr"), b"v/1\x01\x02\x00\x00\x00 truncated").expect("write");
    for args in [&["info", "broken.exr"][..], &["info", "broken.exr", "--json"], &["info", "missing.exr"]] {
        let o = run(args, d);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(args[1]) && err.lines().count() == 1, "{err}");
        assert!(o.stdout.is_empty());
    }
}
