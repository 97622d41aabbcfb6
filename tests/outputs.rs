//! Output files by name (SPEC section 8): the format follows the extension, PNGs go through the
//! display transform (--exposure, --tonemap) and linear files never do, data maps as PNG are
//! greyscale, and a name without a format is refused before anything is rendered.

mod common;

use std::path::Path;
use std::process::{Command, Output};

use embrace::film::{DisplayOptions, Tonemap};

fn studio() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/studio.glb").to_string_lossy().into_owned()
}

/// `embrace render studio.glb` at 16×16, 2 spp unless `extra` names --spp, with `extra`, in `cwd`.
fn render(extra: &[&str], cwd: &Path) -> Output {
    let scene = studio();
    let mut args = vec!["render", &scene, "--width", "16", "--height", "16", "--quiet"];
    if !extra.contains(&"--spp") {
        args.extend(["--spp", "2"]);
    }
    args.extend(extra);
    Command::new(common::bin()).args(&args).current_dir(cwd).output().expect("run embrace")
}

fn ok(o: &Output) {
    assert!(o.status.success(), "exit {:?}: {}", o.status.code(), String::from_utf8_lossy(&o.stderr));
}

fn read(dir: &Path, name: &str) -> Vec<u8> {
    std::fs::read(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .expect("read_dir")
        .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
        .collect();
    v.sort();
    v
}

/// The magic bytes each format starts with.
fn has_magic(bytes: &[u8], ext: &str) -> bool {
    match ext.to_ascii_lowercase().as_str() {
        "exr" => bytes.starts_with(&[0x76, 0x2f, 0x31, 0x01]),
        "png" => bytes.starts_with(b"\x89PNG\r\n\x1a\n"),
        "hdr" => bytes.starts_with(b"#?RADIANCE") || bytes.starts_with(b"#?RGBE"),
        "pfm" => bytes.starts_with(b"PF\n"),
        _ => false,
    }
}

#[test]
fn each_extension_writes_its_format_for_the_image_and_the_data_maps() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    for ext in ["exr", "png", "hdr", "pfm", "EXR", "Png", "HDR", "pFm"] {
        let (o, v, s) = (format!("o-{ext}.{ext}"), format!("v-{ext}.{ext}"), format!("s-{ext}.{ext}"));
        ok(&render(&["-o", &o, "--variance", &v, "--spp-map", &s], d));
        for f in [&o, &v, &s] {
            assert!(has_magic(&read(d, f), ext), "{f} does not start with the magic bytes of .{ext}");
        }
    }
}

#[test]
fn pfm_holds_the_exr_pixels_bottom_row_first() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    ok(&render(&["-o", "a.exr"], d));
    ok(&render(&["-o", "a.pfm"], d));
    let (w, h, px) = embrace::film::read_exr(&d.join("a.exr")).expect("exr");
    let bytes = read(d, "a.pfm");
    let head = format!("PF\n{w} {h}\n-1.0\n");
    assert!(bytes.starts_with(head.as_bytes()), "{:?}", String::from_utf8_lossy(&bytes[..16]));
    let floats: Vec<f32> =
        bytes[head.len()..].chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
    assert_eq!(floats.len(), px.len() * 3);
    for (i, p) in px.iter().enumerate() {
        let (x, y) = (i % w as usize, i / w as usize);
        let j = ((h as usize - 1 - y) * w as usize + x) * 3;
        assert_eq!(&floats[j..j + 3], &[p.x, p.y, p.z], "pixel ({x}, {y})");
    }
    assert!(px.iter().any(|p| p.x != px[0].x), "a flat image cannot show the row order");
}

#[test]
fn names_without_a_format_are_refused_before_rendering() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let cases: [(&[&str], &str); 11] = [
        (&["-o", "x.txt"], "x.txt"),
        (&["-o", "x"], "x"),
        (&["-o", "x.exr", "--png", "p.exr"], "p.exr"),
        (&["-o", "x.exr", "--png", "p"], "--png"),
        (&["-o", "x.exr", "--variance", "v.tiff"], "v.tiff"),
        (&["-o", "x.exr", "--spp-map", "m.jpg"], "m.jpg"),
        (&["-o", "x.png", "--exposure", "nan"], "--exposure"),
        (&["-o", "x.png", "--exposure", "inf"], "--exposure"),
        (&["-o", "x.png", "--exposure", "-inf"], "--exposure"),
        (&["-o", "x.png", "--exposure", "bright"], "--exposure"),
        (&["-o", "x.png", "--tonemap", "foo"], "--tonemap"),
    ];
    for (extra, names) in cases {
        let o = render(extra, d);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{extra:?}: one line: {err:?}");
        assert!(err.contains(names), "{extra:?}: should name {names}: {err}");
        assert!(!err.contains("panicked"), "{extra:?}: {err}");
        assert!(files_in(d).is_empty(), "{extra:?} left {:?}", files_in(d));
    }
    let unknown = render(&["-o", "x.txt"], d);
    let err = String::from_utf8_lossy(&unknown.stderr);
    for ext in [".exr", ".png", ".hdr", ".pfm"] {
        assert!(err.contains(ext), "the refusal should list {ext}: {err}");
    }
    // merge checks the names before it reads a part (this one does not exist).
    let m = Command::new(common::bin()).args(["merge", "missing.part", "-o", "m.txt"]).current_dir(d).output();
    let m = m.expect("run embrace");
    let err = String::from_utf8_lossy(&m.stderr);
    assert_eq!(m.status.code(), Some(2), "{err}");
    assert!(err.contains("m.txt") && !err.contains("missing.part"), "{err}");
    let c = Command::new(common::bin()).args(["compare", &studio(), "--tonemap", "foo"]).current_dir(d).output();
    assert_eq!(c.expect("run embrace").status.code(), Some(2));
    assert!(files_in(d).is_empty(), "left {:?}", files_in(d));
}

#[test]
fn a_png_output_is_the_display_transform_of_the_exr() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let mut exrs = Vec::new();
    let mut pngs = Vec::new();
    for (i, (ev, curve)) in [("0", "agx"), ("2", "agx"), ("-1.5", "aces"), ("0.5", "clamp")].into_iter().enumerate() {
        let (e, p, q) = (format!("{i}.exr"), format!("{i}.png"), format!("{i}-o.PNG"));
        ok(&render(&["-o", &e, "--png", &p, "--exposure", ev, "--tonemap", curve], d));
        ok(&render(&["-o", &q, "--exposure", ev, "--tonemap", curve], d));
        assert_eq!(read(d, &p), read(d, &q), "-o {q} differs from --png {p}");
        let (w, h, px) = embrace::film::read_exr(&d.join(&e)).expect("exr");
        let decoded = image::open(d.join(&p)).expect("png").into_rgb8();
        assert_eq!(decoded.dimensions(), (w, h));
        let tonemap = match curve {
            "agx" => Tonemap::Agx,
            "aces" => Tonemap::Aces,
            _ => Tonemap::Clamp,
        };
        let display = DisplayOptions { exposure: ev.parse().expect("ev"), tonemap };
        for (got, p) in decoded.pixels().zip(&px) {
            assert_eq!(got.0, display.encode(*p), "--exposure {ev} --tonemap {curve} at {p:?}");
        }
        exrs.push(common::exr_image(&d.join(&e)));
        pngs.push(read(d, &p));
    }
    assert!(exrs.windows(2).all(|w| w[0] == w[1]), "--exposure/--tonemap changed the EXR's pixels or attributes");
    for i in 0..pngs.len() {
        for j in 0..i {
            assert_ne!(pngs[i], pngs[j], "PNGs {i} and {j} should differ");
        }
    }
}

#[test]
fn data_maps_as_png_are_greyscale_scaled_to_their_maximum() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    // Adaptive, so that the pixels' counts differ.
    let adaptive = ["--spp", "64", "--noise-threshold", "0.1", "--exposure", "3", "--tonemap", "aces"];
    let mut a = adaptive.to_vec();
    a.extend(["-o", "a.exr", "--spp-map", "s.exr", "--variance", "v.exr"]);
    ok(&render(&a, d));
    let mut b = adaptive.to_vec();
    b.extend(["-o", "b.exr", "--spp-map", "s.png", "--variance", "v.png"]);
    ok(&render(&b, d));
    for (exr, png) in [("s.exr", "s.png"), ("v.exr", "v.png")] {
        let (w, h, map) = embrace::film::read_exr(&d.join(exr)).expect("exr map");
        let img = image::open(d.join(png)).expect("png map");
        assert_eq!(img.color(), image::ColorType::L8, "{png} is a greyscale PNG");
        let rgb = img.to_rgb8();
        assert_eq!(rgb.dimensions(), (w, h));
        assert!(rgb.pixels().all(|p| p.0[0] == p.0[1] && p.0[1] == p.0[2]), "{png}: R = G = B");
        let grey: Vec<f32> = map.iter().map(|p| (p.x + p.y + p.z) / 3.0).collect();
        let max = grey.iter().copied().fold(0.0f32, f32::max);
        assert!(max > 0.0, "{exr} is all zero");
        for (g, v) in img.to_luma8().pixels().zip(&grey) {
            // Linear in the value (never tone-mapped, whatever --exposure and --tonemap say).
            assert_eq!(g.0[0], ((v / max) * 255.0 + 0.5) as u8, "{png}: value {v} of max {max}");
        }
    }
    let (_, _, counts) = embrace::film::read_exr(&d.join("s.exr")).expect("spp map");
    assert!(counts.iter().any(|c| c.x != counts[0].x), "the counts should differ for the test to mean anything");
}
