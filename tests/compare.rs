//! `render --time` and `embrace compare`: progressive renders equal fixed-spp renders bit for
//! bit, the comparison writes its CSV, charts and grid, errors shrink with the budget, and bad
//! arguments are exit 2 with one line.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use embrace::compare::CSV_COLUMNS;

fn run(args: &[&str], cwd: &Path) -> Output {
    Command::new(common::bin()).args(args).current_dir(cwd).output().expect("run embrace")
}

fn studio() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/studio.glb").to_string_lossy().into_owned()
}

fn ok(o: &Output, what: &str) {
    assert!(o.status.success(), "{what}: exit {:?}: {}", o.status.code(), String::from_utf8_lossy(&o.stderr));
}

fn stats_spp(path: &Path) -> u32 {
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(path).expect("stats")).expect("json");
    v["spp"].as_u64().expect("spp") as u32
}

/// Renders with `--time budget`, then with `--spp` of the count it reached; returns that count
/// and whether the two EXR files hold the same image (pixels and attributes, SPEC section 8).
fn time_then_spp(sampler: &str, budget: &str, dir: &Path) -> (u32, bool) {
    let scene = studio();
    let common = ["--width", "24", "--height", "16", "--sampler", sampler, "--threads", "2", "--quiet"];
    let t_exr = format!("{sampler}-time.exr");
    let t_json = format!("{sampler}-time.json");
    let mut a = vec!["render", &scene, "-o", &t_exr, "--time", budget, "--stats", &t_json];
    a.extend(common);
    ok(&run(&a, dir), "render --time");
    let n = stats_spp(&dir.join(&t_json));
    let n_text = n.to_string();
    let s_exr = format!("{sampler}-spp.exr");
    let mut b = vec!["render", &scene, "-o", &s_exr, "--spp", &n_text];
    b.extend(common);
    ok(&run(&b, dir), "render --spp");
    let same = common::same_image(&dir.join(&t_exr), &dir.join(&s_exr));
    (n, same)
}

#[test]
fn time_budget_reaches_spp_and_equals_a_fixed_spp_render() {
    let dir = tempfile::tempdir().expect("tempdir");
    for sampler in ["sobol", "random", "halton"] {
        let (n, same) = time_then_spp(sampler, "0.25", dir.path());
        assert!(n > 1, "{sampler}: --time 0.25 reached only {n} spp on a 24×16 image");
        assert!(same, "{sampler}: --time image that reached {n} spp differs from --spp {n}");
    }
}

#[test]
fn stratified_time_passes_are_whole_sets_of_sixteen() {
    let dir = tempfile::tempdir().expect("tempdir");
    // A budget far below one pass: exactly one pass of 16 is rendered, and it is --spp 16.
    for sampler in ["stratified", "nrooks"] {
        let (n, same) = time_then_spp(sampler, "0.000001", dir.path());
        assert_eq!(n, 16, "{sampler}");
        assert!(same, "{sampler}: one progressive pass differs from --spp 16");
    }
    let o = run(
        &["render", &studio(), "--width", "24", "--height", "16", "--sampler", "stratified", "--time", "0.3"]
            .into_iter()
            .chain(["--stats", "s.json", "-o", "s.exr", "--quiet"])
            .collect::<Vec<_>>(),
        dir.path(),
    );
    ok(&o, "stratified --time 0.3");
    let n = stats_spp(&dir.path().join("s.json"));
    assert!(n >= 16 && n.is_multiple_of(16), "stratified reached {n} spp, not a multiple of 16");
}

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).expect("csv");
    let mut lines = text.lines();
    let header = lines.next().expect("header").split(',').map(String::from).collect();
    (header, lines.map(|l| l.split(',').map(String::from).collect()).collect())
}

fn column<'a>(header: &[String], rows: &'a [Vec<String>], name: &str) -> Vec<&'a str> {
    let i = header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name}"));
    rows.iter().map(|r| r[i].as_str()).collect()
}

#[test]
fn compare_writes_csv_charts_grid_and_reuses_the_reference() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = studio();
    let args = [
        "compare",
        &scene,
        "--methods",
        "mis/sobol,bsdf/random",
        "--spp",
        "4,1",
        "--seeds",
        "2",
        "--reference-spp",
        "64",
        "--width",
        "24",
        "--height",
        "16",
        "--out",
        "out",
        "--threads",
        "2",
    ];
    let o = run(&args, dir.path());
    ok(&o, "compare");
    let out = dir.path().join("out");
    let (header, rows) = read_csv(&out.join("results.csv"));
    assert_eq!(header, CSV_COLUMNS.map(String::from).to_vec());
    // Budgets 1 and 4: 1 is in the lower half of the range (2 seeds), 4 above it (1 seed).
    assert_eq!(rows.len(), 2 * (2 + 1), "rows: {rows:?}");
    assert!(rows.iter().all(|r| r.len() == CSV_COLUMNS.len()));
    let methods = column(&header, &rows, "method");
    assert_eq!(methods.iter().filter(|m| **m == "mis/sobol").count(), 3);
    assert_eq!(methods.iter().filter(|m| **m == "bsdf/random").count(), 3);
    assert!(column(&header, &rows, "budget_kind").iter().all(|k| *k == "spp"));
    for name in ["seconds", "rays", "rmse", "rel_mse"] {
        for v in column(&header, &rows, name) {
            let x: f64 = v.parse().unwrap_or_else(|_| panic!("{name} = {v}"));
            assert!(x.is_finite() && x > 0.0, "{name} = {v}");
        }
    }
    for f in embrace::compare::output_files(&out) {
        let len = std::fs::metadata(&f).map(|m| m.len()).unwrap_or(0);
        assert!(len > 0, "{} missing or empty", f.display());
    }
    for png in ["grid.png", "error_vs_time.png", "error_vs_spp.png"] {
        image::open(out.join(png)).unwrap_or_else(|e| panic!("{png}: {e}"));
    }
    let svg = std::fs::read_to_string(out.join("error_vs_spp.svg")).expect("svg");
    assert!(svg.contains("<svg") && svg.contains("mis/sobol"));
    let refs: Vec<PathBuf> = std::fs::read_dir(&out)
        .expect("dir")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "exr"))
        .collect();
    assert_eq!(refs.len(), 1, "one cached reference: {refs:?}");
    let before = std::fs::metadata(&refs[0]).and_then(|m| m.modified()).expect("mtime");

    // A second run with the same key reuses the cached reference instead of rendering it.
    let again = run(&args, dir.path());
    ok(&again, "compare again");
    assert!(String::from_utf8_lossy(&again.stderr).contains("reusing the cached reference"));
    assert_eq!(std::fs::metadata(&refs[0]).and_then(|m| m.modified()).expect("mtime"), before);

    // Equal-time budgets record the spp each render reached.
    let o = run(
        &[
            "compare",
            &scene,
            "--methods",
            "mis/halton,env/stratified",
            "--times",
            "0.02,0.05",
            "--seeds",
            "1",
            "--reference",
            refs[0].to_str().expect("utf-8"),
            "--width",
            "24",
            "--height",
            "16",
            "--out",
            "timed",
            "--quiet",
        ],
        dir.path(),
    );
    ok(&o, "compare --times");
    let (header, rows) = read_csv(&dir.path().join("timed/results.csv"));
    assert_eq!(rows.len(), 4);
    assert!(column(&header, &rows, "budget_kind").iter().all(|k| *k == "seconds"));
    for (m, n) in column(&header, &rows, "method").iter().zip(column(&header, &rows, "spp")) {
        let n: u32 = n.parse().expect("spp");
        assert!(n > 0, "{m} reached 0 spp");
        if m.ends_with("stratified") {
            assert!(n.is_multiple_of(16), "{m} reached {n} spp");
        }
    }
    assert!(dir.path().join("timed/grid.png").exists());
}

#[test]
fn error_shrinks_with_the_budget_for_an_unbiased_method() {
    let dir = tempfile::tempdir().expect("tempdir");
    // A diffuse sphere in the uniform furnace: light-tailed noise, so that a handful of seeds
    // measures the RMSE well (a small sun's rare fireflies would make 4-spp RMSE erratic).
    let scene = common::furnace_sphere(dir.path(), 0.7);
    let o = run(
        &[
            "compare",
            scene.to_str().expect("utf-8"),
            "--methods",
            "mis/random,mis/sobol",
            "--spp",
            "4,64",
            "--seeds",
            "4",
            "--reference-spp",
            "1024",
            "--width",
            "24",
            "--height",
            "16",
            "--out",
            "out",
            "--quiet",
        ],
        dir.path(),
    );
    ok(&o, "compare");
    let (header, rows) = read_csv(&dir.path().join("out/results.csv"));
    for method in ["mis/random", "mis/sobol"] {
        let mean = |spp: &str| {
            let v: Vec<f64> = rows
                .iter()
                .zip(column(&header, &rows, "method"))
                .zip(column(&header, &rows, "spp"))
                .filter(|((_, m), n)| *m == method && *n == spp)
                .map(|((r, _), _)| {
                    r[header.iter().position(|h| h == "rmse").expect("rmse")].parse::<f64>().expect("f64")
                })
                .collect();
            assert!(!v.is_empty(), "{method} at {spp} spp: no rows");
            v.iter().sum::<f64>() / v.len() as f64
        };
        let (e4, e64) = (mean("4"), mean("64"));
        // 16× the samples: an unbiased estimator's RMSE drops about 4×; ask for at least 2×.
        assert!(e64 < 0.5 * e4, "{method}: RMSE {e64} at 64 spp vs {e4} at 4 spp");
    }
}

/// Exit 2, one line on stderr, no panic, and no results written.
fn assert_input_error(o: &Output, dir: &Path, what: &str) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{what}: exit {:?}, stderr: {err}", o.status.code());
    assert_eq!(err.trim_end().lines().count(), 1, "{what}: stderr should be one line: {err:?}");
    assert!(!err.contains("panicked"), "{what}: {err}");
    assert!(!dir.join("out/results.csv").exists(), "{what}: wrote results");
}

#[test]
fn bad_arguments_exit_2_with_one_line() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let scene = studio();
    let small = embrace::film::write_exr(&d.join("small.exr"), 8, 8, &[embrace::Rgb::ONE; 64]);
    small.expect("write small.exr");
    std::fs::write(d.join("garbage.exr"), b"not an exr").expect("write");
    let owned = |args: &[&str]| -> Vec<String> { args.iter().map(|s| s.to_string()).collect() };
    let base = |extra: &[&str]| -> Vec<String> {
        let common = ["compare", &scene, "--width", "24", "--height", "16", "--out", "out", "--reference-spp", "4"];
        owned(&[&common[..], extra].concat())
    };
    // The reference cases go without --reference-spp, which --reference excludes.
    let with_reference = |file: &str, extra: &[&str]| -> Vec<String> {
        let common = ["compare", &scene, "--methods", "mis/sobol", "--spp", "1", "--out", "out", "--reference", file];
        owned(&[&common[..], extra].concat())
    };
    let cases: Vec<(&str, Vec<String>)> = vec![
        ("method without sampler", base(&["--methods", "mis", "--spp", "1"])),
        ("unknown strategy", base(&["--methods", "foo/sobol", "--spp", "1"])),
        ("unknown sampler", base(&["--methods", "mis/foo", "--spp", "1"])),
        ("unknown backend", base(&["--methods", "mis/sobol/bogus", "--spp", "1"])),
        ("too many parts", base(&["--methods", "mis/sobol/embree/x", "--spp", "1"])),
        ("repeated method", base(&["--methods", "mis/sobol,mis/sobol", "--spp", "1"])),
        ("empty methods", base(&["--methods", "", "--spp", "1"])),
        ("no methods", base(&["--spp", "1"])),
        ("empty spp", base(&["--methods", "mis/sobol", "--spp", ""])),
        ("empty item", base(&["--methods", "mis/sobol", "--spp", "1,,4"])),
        ("zero spp", base(&["--methods", "mis/sobol", "--spp", "0"])),
        ("bad time", base(&["--methods", "mis/sobol", "--times", "-1"])),
        ("empty times", base(&["--methods", "mis/sobol", "--times", " "])),
        ("no budgets", base(&["--methods", "mis/sobol"])),
        ("spp and times", base(&["--methods", "mis/sobol", "--spp", "1", "--times", "1"])),
        ("zero seeds", base(&["--methods", "mis/sobol", "--spp", "1", "--seeds", "0"])),
        ("bad crop", base(&["--methods", "mis/sobol", "--spp", "1", "--crop", "20,0,10,10"])),
        ("crop past u32", base(&["--methods", "mis/sobol", "--spp", "1", "--crop", "4294967295,0,1,1"])),
        ("crop with a junk item", base(&["--methods", "mis/sobol", "--spp", "1", "--crop", "0,0,4,4,x"])),
        ("missing reference", with_reference("nope.exr", &[])),
        ("unreadable reference", with_reference("garbage.exr", &[])),
        ("wrong-size reference", with_reference("small.exr", &["--width", "24", "--height", "16"])),
        ("render --spp with --time", owned(&["render", &scene, "--spp", "4", "--time", "1", "-o", "x.exr"])),
        ("render --time 0", owned(&["render", &scene, "--time", "0", "-o", "x.exr"])),
        ("render --time nan", owned(&["render", &scene, "--time", "NaN", "-o", "x.exr"])),
    ];
    for (what, args) in cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = run(&args, d);
        assert_input_error(&o, d, what);
        if what.contains("reference") {
            let err = String::from_utf8_lossy(&o.stderr);
            assert!(err.contains(".exr"), "{what}: the message should name the file: {err}");
        }
        assert!(!d.join("x.exr").exists(), "{what}: left x.exr behind");
    }
}
