//! Partial renders, merge, checkpoints and resume (issue 16, SPEC section 7): parts merge to the
//! image of a one-process render for any split (every channel's bits and the header attributes
//! but command and seconds), refusals are exit 2 with one line and no output, a resumed render
//! (also under --time) gives the image of an uninterrupted one, and SIGINT or
//! SIGTERM stop a render cleanly with its checkpoint and image written.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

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

fn read(dir: &Path, name: &str) -> Vec<u8> {
    std::fs::read(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn stats(dir: &Path, name: &str) -> serde_json::Value {
    serde_json::from_slice(&read(dir, name)).expect("stats json")
}

/// A small studio render's arguments, plus `extra`.
fn small<'a>(scene: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut a = vec!["render", scene, "--width", "24", "--height", "16", "--quiet"];
    a.extend_from_slice(extra);
    a
}

/// Renders `ranges` as parts (threads alternating 1 and 2), merges them, and checks the merged
/// EXR and variance EXR against the one-process render's images; returns the merge's stats.
fn merge_matches(dir: &Path, sampler: &[&str], n: u32, ranges: &[(u32, u32)], tag: &str) -> serde_json::Value {
    let scene = studio();
    let n_text = n.to_string();
    let (full, full_var) = (format!("{tag}-full.exr"), format!("{tag}-full-var.exr"));
    let mut a = small(&scene, &["--spp", &n_text, "-o", &full, "--variance", &full_var, "--threads", "2"]);
    a.extend_from_slice(sampler);
    ok(&run(&a, dir), "one-process render");
    let mut parts = Vec::new();
    for (i, &(lo, hi)) in ranges.iter().enumerate() {
        let (range, part) = (format!("{lo}..{hi}"), format!("{tag}-{i}.part"));
        let threads = if i % 2 == 0 { "1" } else { "2" };
        let mut a = small(&scene, &["--samples", &range, "--partial", &part, "--threads", threads]);
        a.extend_from_slice(sampler);
        if sampler.contains(&"stratified") {
            a.extend_from_slice(&["--spp", &n_text]);
        }
        ok(&run(&a, dir), &format!("part {range}"));
        assert!(!dir.join(format!("{tag}-{i}.exr")).exists());
        parts.push(part);
    }
    let (merged, merged_var, json) = (format!("{tag}-m.exr"), format!("{tag}-m-var.exr"), format!("{tag}-m.json"));
    let mut m = vec!["merge"];
    m.extend(parts.iter().rev().map(String::as_str));
    m.extend(["-o", &merged, "--variance", &merged_var, "--stats", &json, "--quiet"]);
    ok(&run(&m, dir), "merge");
    common::assert_same_image(
        &dir.join(&full),
        &dir.join(&merged),
        &format!("{tag}: merged EXR against --spp {n} ({ranges:?})"),
    );
    let what = format!("{tag}: merged variance ({ranges:?})");
    common::assert_same_image(&dir.join(&full_var), &dir.join(&merged_var), &what);
    stats(dir, &json)
}

#[test]
fn parts_merge_to_the_bytes_of_one_render_for_2_3_and_7_parts() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    // On the 64-sample block boundary, off it, and a mix (one-sample parts included).
    let two = merge_matches(d, &[], 70, &[(0, 64), (64, 70)], "two");
    assert_eq!(two["spp"], 70);
    assert_eq!(two["samples"], serde_json::json!([[0, 70]]));
    assert_eq!(two["gaps"], serde_json::json!([]));
    assert_eq!(two["parts"].as_array().map(Vec::len), Some(2));
    assert!(two["rays_traced"].as_u64().unwrap_or(0) > 0 && two["seconds_render_parts"].as_f64().unwrap_or(0.0) > 0.0);
    merge_matches(d, &[], 70, &[(0, 23), (23, 41), (41, 70)], "three");
    let seven = [(0, 1), (1, 10), (10, 11), (11, 32), (32, 50), (50, 64), (64, 70)];
    merge_matches(d, &[], 70, &seven, "seven");
    merge_matches(d, &["--sampler", "random"], 70, &[(0, 5), (5, 69), (69, 70)], "random");
    merge_matches(d, &["--sampler", "stratified"], 36, &[(0, 7), (7, 36)], "stratified");
}

#[test]
fn merged_partials_equal_the_one_process_sums_and_merge_again() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let scene = studio();
    ok(&run(&small(&scene, &["--samples", "0..30", "--partial", "all.part"]), d), "all");
    for (r, p) in [("0..7", "a.part"), ("7..19", "b.part"), ("19..30", "c.part")] {
        ok(&run(&small(&scene, &["--samples", r, "--partial", p, "--stats", &format!("{p}.json")]), d), r);
    }
    let b = stats(d, "b.part.json");
    assert_eq!((b["spp"].as_u64(), b["samples"].clone()), (Some(12), serde_json::json!([[7, 19]])));
    assert_eq!((b["partial"].as_str(), b["output"].clone()), (Some("b.part"), serde_json::Value::Null));
    assert!(!d.join("studio.exr").exists(), "--partial alone writes no EXR");
    ok(&run(&["merge", "a.part", "b.part", "--partial", "ab.part", "--quiet"], d), "merge a b");
    ok(&run(&["merge", "ab.part", "c.part", "--partial", "abc.part", "-o", "abc.exr", "--quiet"], d), "merge ab c");
    let all = Partial::read(&d.join("all.part")).expect("all");
    let abc = Partial::read(&d.join("abc.part")).expect("abc");
    assert_eq!(all.sums, abc.sums, "hierarchical merge differs from the one-process sums");
    assert_eq!(abc.header.samples.0, vec![(0, 30)]);
    assert_eq!(abc.header.identity, all.header.identity);
    assert_eq!(abc.header.written_by, "merge");
    // A gap is allowed: the image is the mean of the samples present, and stderr says so.
    let o = run(&["merge", "a.part", "c.part", "-o", "gap.exr", "--stats", "gap.json"], d);
    ok(&o, "merge with a gap");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("0..7, 19..30") && err.contains("missing: 7..19"), "{err}");
    let g = stats(d, "gap.json");
    assert_eq!(g["spp"], 18);
    assert_eq!(g["gaps"], serde_json::json!([[7, 19]]));
}

/// Exit 2, one line on stderr naming `names`, and no file in `cwd` but `keep`.
fn assert_refused(o: &Output, cwd: &Path, keep: &[&str], names: &[&str], what: &str) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{what}: exit {:?}: {err}", o.status.code());
    assert_eq!(err.trim_end().lines().count(), 1, "{what}: stderr should be one line: {err:?}");
    assert!(!err.contains("panicked"), "{what}: {err}");
    for n in names {
        assert!(err.contains(n), "{what}: the message should name {n}: {err}");
    }
    let mut left: Vec<String> = std::fs::read_dir(cwd)
        .expect("read_dir")
        .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
        .filter(|n| !keep.contains(&n.as_str()))
        .collect();
    left.sort();
    assert!(left.is_empty(), "{what}: left files behind: {left:?}");
}

#[test]
fn merge_and_resume_refuse_other_renders_overlaps_and_damaged_parts() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let scene_path = common::furnace_sphere(d, 0.5);
    let scene = scene_path.to_str().expect("utf-8").to_owned();
    let part = |range: &str, out: &str, extra: &[&str]| {
        let mut a = vec!["render", &scene, "--width", "8", "--height", "8", "--samples", range, "--partial", out];
        a.extend_from_slice(extra);
        a.push("--quiet");
        ok(&run(&a, d), out);
    };
    part("0..10", "a.part", &[]);
    part("10..20", "b.part", &[]);
    part("5..15", "overlap.part", &[]);
    part("10..20", "seed.part", &["--seed", "1"]);
    part("10..20", "depth.part", &["--max-depth", "3"]);
    part("10..20", "sampler.part", &["--sampler", "halton"]);
    part("10..20", "lights.part", &["--light-samples", "2"]);
    part("10..20", "plain.part", &["--no-mis-compensation"]);
    // A map instead of the uniform sky, and the same map file with other bytes.
    let sky = |v: u8| {
        let mut b = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 1 +X 2\n".to_vec();
        b.extend([v, v, v, 129, v, v, v, 129]);
        std::fs::write(d.join("sky.hdr"), b).expect("write map");
    };
    sky(128);
    part("10..20", "map.part", &["--env", "sky.hdr"]);
    part("20..30", "map2.part", &["--env", "sky.hdr", "--env-rotate", "90"]);
    part("20..30", "nearest.part", &["--env", "sky.hdr", "--env-filter", "nearest"]);
    sky(100);
    part("20..30", "map3.part", &["--env", "sky.hdr"]);
    {
        let mut a = vec!["render", &scene, "--width", "9", "--height", "8", "--samples", "10..20"];
        a.extend(["--partial", "size.part", "--quiet"]);
        ok(&run(&a, d), "size");
    }
    // The same scene file with other bytes (another albedo).
    let bytes_a = std::fs::read(&scene_path).expect("scene");
    std::fs::create_dir(d.join("other")).expect("mkdir");
    std::fs::copy(common::furnace_sphere(&d.join("other"), 0.6), &scene_path).expect("copy");
    std::fs::remove_dir_all(d.join("other")).expect("rm");
    part("10..20", "scene.part", &[]);
    std::fs::write(&scene_path, &bytes_a).expect("restore");
    let bytes = std::fs::read(d.join("b.part")).expect("b");
    std::fs::write(d.join("truncated.part"), &bytes[..bytes.len() - 7]).expect("write");
    let mut corrupt = bytes.clone();
    let mid = corrupt.len() - 500;
    corrupt[mid] ^= 1;
    std::fs::write(d.join("corrupt.part"), &corrupt).expect("write");
    std::fs::write(d.join("junk.part"), b"not a partial file at all").expect("write");

    let keep: Vec<String> =
        std::fs::read_dir(d).expect("ls").map(|e| e.expect("e").file_name().to_string_lossy().into_owned()).collect();
    let keep: Vec<&str> = keep.iter().map(String::as_str).collect();
    let cases: &[(&str, &[&str])] = &[
        ("scene.part", &["scene.part", "a.part", "scene bytes"]),
        ("seed.part", &["seed.part", "a.part", "seed 1 in seed.part, 0 in a.part"]),
        ("depth.part", &["depth.part", "max_depth"]),
        ("sampler.part", &["sampler.part", "sampler halton in sampler.part, sobol in a.part"]),
        ("lights.part", &["lights.part", "light_samples"]),
        ("plain.part", &["plain.part", "mis_compensation"]),
        ("map.part", &["map.part", "by the uniform sky in a.part"]),
        ("size.part", &["size.part", "width 9 in size.part, 8 in a.part"]),
        ("overlap.part", &["a.part", "overlap.part", "overlap", "5..10"]),
        ("a.part", &["a.part", "named twice"]),
        ("truncated.part", &["truncated.part", "truncated"]),
        ("corrupt.part", &["corrupt.part", "checksum"]),
        ("junk.part", &["junk.part", "not an embrace partial file"]),
    ];
    let o = run(&["merge", "map.part", "map2.part", "-o", "out.exr"], d);
    assert_refused(&o, d, &keep, &["map2.part", "env_rotate 90.0 in map2.part, 0.0 in map.part"], "another rotation");
    // Another --env-filter is another image (the default is bilinear).
    let o = run(&["merge", "map.part", "nearest.part", "-o", "out.exr"], d);
    let names = ["nearest.part", "env_filter nearest in nearest.part, bilinear in map.part"];
    assert_refused(&o, d, &keep, &names, "another filter");
    let o = run(&["merge", "map.part", "map3.part", "-o", "out.exr"], d);
    assert_refused(&o, d, &keep, &["map3.part", "other map bytes"], "another map");
    for (second, names) in cases {
        let o = run(&["merge", "a.part", second, "-o", "out.exr", "--partial", "out.part", "--png", "out.png"], d);
        assert_refused(&o, d, &keep, names, &format!("merge a.part {second}"));
    }
    // Resume refuses a checkpoint of another render, one past the range asked for, or damaged.
    let before = std::fs::read(d.join("a.part")).expect("a");
    let resume = |extra: &[&str]| {
        let mut a = vec!["render", &scene, "--width", "8", "--height", "8", "-o", "out.exr", "--quiet"];
        a.extend_from_slice(extra);
        run(&a, d)
    };
    let resumes: &[(&[&str], &[&str])] = &[
        (&["--resume", "a.part", "--seed", "3"], &["a.part", "cannot resume", "seed"]),
        (&["--resume", "a.part", "--spp", "5"], &["a.part", "0..10", "0..5"]),
        (&["--resume", "b.part", "--spp", "30"], &["b.part", "10..20"]),
        (&["--resume", "corrupt.part", "--spp", "30"], &["corrupt.part", "checksum"]),
        (&["--resume", "missing.part"], &["missing.part"]),
        (&["--resume", "a.part", "--max-depth", "2"], &["a.part", "max_depth 8 in a.part, 2 in this render"]),
    ];
    for (extra, names) in resumes {
        assert_refused(&resume(extra), d, &keep, names, &format!("resume {extra:?}"));
    }
    assert!(std::fs::read(d.join("a.part")).expect("a") == before, "a refused resume must not touch the checkpoint");
    let bad_args: &[(&[&str], &str)] = &[
        (&["--samples", "5..3"], "--samples"),
        (&["--samples", "4..4"], "--samples"),
        (&["--samples", "x..9"], "--samples"),
        (&["--samples", "0..10", "--spp", "8"], "--spp 8"),
        (&["--samples", "5..10", "--sampler", "stratified"], "--spp N"),
        (&["--samples", "0..10", "--time", "1"], "--time"),
        (&["--checkpoint", "c.part", "--checkpoint-every", "-1"], "--checkpoint-every"),
        (&["--checkpoint", "out.exr"], "out.exr"),
    ];
    for (extra, name) in bad_args {
        assert_refused(&resume(extra), d, &keep, &[name], &format!("render {extra:?}"));
    }
    let o = run(&["merge", "a.part"], d);
    assert_refused(&o, d, &keep, &["--output"], "merge without an output");
}

#[test]
fn resumed_renders_give_the_bytes_of_uninterrupted_ones() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let scene = studio();
    ok(&run(&small(&scene, &["--spp", "40", "-o", "full.exr", "--variance", "full-var.exr"]), d), "full");
    // A checkpoint of 17 samples (as a stopped render leaves it), resumed to 40; checkpoints go
    // on to the resumed file.
    ok(&run(&small(&scene, &["--spp", "40", "--samples", "0..17", "--partial", "c.part"]), d), "first 17");
    let o = run(
        &["render", &scene, "--width", "24", "--height", "16", "--spp", "40", "--resume", "c.part", "-o", "r.exr"]
            .into_iter()
            .chain(["--variance", "r-var.exr", "--stats", "r.json"])
            .collect::<Vec<_>>(),
        d,
    );
    ok(&o, "resume");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("resumed from c.part at 17 spp"), "{err}");
    common::assert_same_image(&d.join("full.exr"), &d.join("r.exr"), "resumed image against the uninterrupted one");
    common::assert_same_image(&d.join("full-var.exr"), &d.join("r-var.exr"), "resumed variance");
    let s = stats(d, "r.json");
    assert_eq!(s["spp"], 40);
    assert_eq!(s["resumed_from"]["samples"], serde_json::json!([[0, 17]]));
    assert_eq!(s["checkpoints_written"], 1);
    assert_eq!(Partial::read(&d.join("c.part")).expect("c").header.samples.0, vec![(0, 40)]);
    // Resuming a finished render renders nothing and gives the same image.
    ok(&run(&small(&scene, &["--spp", "40", "--resume", "c.part", "-o", "again.exr"]), d), "again");
    common::assert_same_image(&d.join("full.exr"), &d.join("again.exr"), "full.exr against again.exr");
    // A checkpoint after every block equals the partial of the same samples.
    ok(
        &run(&small(&scene, &["--spp", "40", "--checkpoint", "k.part", "--checkpoint-every", "0", "-o", "k.exr"]), d),
        "k",
    );
    ok(&run(&small(&scene, &["--samples", "0..40", "--partial", "p.part"]), d), "p");
    let (k, p) = (Partial::read(&d.join("k.part")).expect("k"), Partial::read(&d.join("p.part")).expect("p"));
    assert_eq!(k.sums, p.sums);
    assert_eq!(k.header.written_by, "checkpoint");
    common::assert_same_image(&d.join("full.exr"), &d.join("k.exr"), "full.exr against k.exr");
    // A partial range resumed within its range.
    ok(&run(&small(&scene, &["--samples", "10..20", "--partial", "q.part"]), d), "10..20");
    ok(&run(&small(&scene, &["--samples", "10..30", "--resume", "q.part", "--partial", "q30.part"]), d), "10..30");
    ok(&run(&small(&scene, &["--samples", "10..30", "--partial", "q30-direct.part"]), d), "10..30 direct");
    let (a, b) =
        (Partial::read(&d.join("q30.part")).expect("q30"), Partial::read(&d.join("q30-direct.part")).expect("q"));
    assert_eq!(a.sums, b.sums);
}

/// The spp a stats file reports.
fn spp(dir: &Path, name: &str) -> u64 {
    stats(dir, name)["spp"].as_u64().expect("spp")
}

#[test]
fn resumed_time_renders_count_the_time_already_spent() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let scene = studio();
    ok(
        &run(&small(&scene, &["--time", "0.2", "--checkpoint", "t.part", "--stats", "t1.json", "-o", "t1.exr"]), d),
        "t1",
    );
    let n1 = spp(d, "t1.json");
    let spent = Partial::read(&d.join("t.part")).expect("t").header.seconds_render;
    assert!(n1 >= 1 && spent > 0.0 && spent <= 0.2 + 0.2, "n1 {n1}, spent {spent}");
    ok(&run(&small(&scene, &["--time", "0.5", "--resume", "t.part", "--stats", "t2.json", "-o", "t2.exr"]), d), "t2");
    let (n2, s2) = (spp(d, "t2.json"), stats(d, "t2.json"));
    assert!(n2 > n1, "resumed --time render added no samples ({n1} → {n2})");
    let all = s2["seconds_render_all_sessions"].as_f64().expect("seconds");
    let this = s2["seconds_render"].as_f64().expect("seconds");
    assert!((all - spent - this).abs() < 1e-9, "{all} ≠ {spent} + {this}");
    assert!(this < 0.5 - spent + 0.25, "the resumed run spent {this} s of a 0.5 s budget with {spent} s spent before");
    let n2_text = n2.to_string();
    ok(&run(&small(&scene, &["--spp", &n2_text, "-o", "t2-spp.exr"]), d), "spp n2");
    common::assert_same_image(
        &d.join("t2.exr"),
        &d.join("t2-spp.exr"),
        &format!("resumed --time image against --spp {n2}"),
    );
    // With the budget already spent, nothing is added.
    ok(&run(&small(&scene, &["--time", "0.01", "--resume", "t.part", "--stats", "t3.json", "-o", "t3.exr"]), d), "t3");
    assert_eq!(spp(d, "t3.json"), n2);
    common::assert_same_image(&d.join("t2.exr"), &d.join("t3.exr"), "t2.exr against t3.exr");
}

/// Spawns a long render with a checkpoint every 0.2 s, sends `signal` once the first checkpoint
/// exists, and checks the exit code, the checkpoint, the image, the stats and the summary line.
fn stop_by(signal: &str, code: i32) {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let scene = studio();
    let args = [
        "render",
        &scene,
        "--width",
        "32",
        "--height",
        "24",
        "--spp",
        "10000000",
        "--threads",
        "2",
        "-o",
        "s.exr",
        "--stats",
        "s.json",
        "--checkpoint",
        "c.part",
        "--checkpoint-every",
        "0.2",
    ];
    let mut child = Command::new(common::bin())
        .args(args)
        .current_dir(d)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let t0 = Instant::now();
    while !d.join("c.part").exists() {
        assert!(t0.elapsed() < Duration::from_secs(60), "no checkpoint after 60 s");
        assert!(child.try_wait().expect("wait").is_none(), "the render ended before its first checkpoint");
        std::thread::sleep(Duration::from_millis(20));
    }
    let pid = child.id().to_string();
    let t_signal = Instant::now();
    assert!(Command::new("kill").args([&format!("-{signal}"), &pid]).status().expect("kill").success());
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        if t_signal.elapsed() > Duration::from_secs(30) {
            let _ = child.kill();
            panic!("the render did not stop within 30 s of {signal}");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().expect("stderr"), &mut err).expect("stderr");
    assert_eq!(status.code(), Some(code), "{signal}: {err}");
    eprintln!("{signal}: stopped {:.2} s after the signal", t_signal.elapsed().as_secs_f64());
    let part = Partial::read(&d.join("c.part")).expect("checkpoint");
    let [(0, k)] = part.header.samples.0[..] else { panic!("checkpoint ranges {:?}", part.header.samples) };
    assert!(k > 0 && k < 10_000_000);
    let s = stats(d, "s.json");
    assert_eq!(s["spp"].as_u64(), Some(u64::from(k)), "stats spp");
    assert_eq!(s["interrupted_by"], signal_name(signal));
    assert!(
        err.contains(&format!("stopped by {}", signal_name(signal))) && err.contains(&format!("at {k} spp")),
        "{err}"
    );
    let k_text = k.to_string();
    let a = ["render", &scene, "--width", "32", "--height", "24", "--spp", &k_text, "-o", "k.exr", "--quiet"];
    ok(&run(&a, d), "render --spp k");
    common::assert_same_image(
        &d.join("s.exr"),
        &d.join("k.exr"),
        &format!("the stopped render's image against that of its {k} samples"),
    );
    let left: Vec<PathBuf> = std::fs::read_dir(d)
        .expect("ls")
        .map(|e| e.expect("e").path())
        .filter(|p| !p.extension().is_some_and(|e| e == "exr" || e == "part" || e == "json"))
        .collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");
}

fn signal_name(signal: &str) -> String {
    format!("SIG{signal}")
}

#[test]
fn sigint_after_the_first_checkpoint_stops_with_130() {
    stop_by("INT", 130);
}

#[test]
fn sigterm_stops_with_143() {
    stop_by("TERM", 143);
}
