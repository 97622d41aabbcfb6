//! Loading environment maps: the real assets in `../shared/assets/hdri/` (skipped when absent) and
//! bad input, each of which must be an `Error::Input` that names the file.

use embrace::env::{Environment, Mapping};
use embrace::error::Error;
use embrace::Rgb;
use std::path::{Path, PathBuf};

/// The shared asset folder, or `None` (with a message) when this checkout has none.
fn assets() -> Option<PathBuf> {
    let candidates = [
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/assets/hdri"),
        PathBuf::from("/work/shared/assets/hdri"),
    ];
    let found = candidates.into_iter().find(|p| p.is_dir());
    if found.is_none() {
        eprintln!("skipping: no shared/assets/hdri folder next to the repository");
    }
    found
}

/// The error of `r`, which must be an input error whose message names `path`.
fn input_error<T>(r: Result<T, Error>, path: &Path) -> String {
    match r {
        Ok(_) => panic!("{}: loaded, but should have failed", path.display()),
        Err(Error::Input(msg)) => {
            assert!(msg.contains(&path.display().to_string()), "message does not name the file: {msg}");
            assert!(!msg.contains('\n'), "not one line: {msg}");
            msg
        }
        Err(e) => panic!("{}: not an input error: {e}", path.display()),
    }
}

fn load(path: &Path, mapping: Mapping, sanitize: bool) -> Result<(Environment, usize), Error> {
    Environment::load(path, mapping, 1.0, 0.0, sanitize)
}

#[test]
fn real_assets_load() {
    let Some(dir) = assets() else { return };
    let cases: [(&str, Mapping, (usize, usize)); 9] = [
        ("quarry_01_1k.hdr", Mapping::LatLong, (1024, 512)),
        ("blouberg_sunrise_2_1k.hdr", Mapping::LatLong, (1024, 512)),
        ("venice_sunset_1k.hdr", Mapping::LatLong, (1024, 512)),
        ("blender_studio_1k.hdr", Mapping::LatLong, (1024, 512)),
        ("blender_interior_1k.hdr", Mapping::LatLong, (1024, 512)),
        ("tests/spot1Lux.hdr", Mapping::LatLong, (1024, 512)),
        ("tests/piz_compressed.exr", Mapping::LatLong, (1024, 512)),
        ("probes/rnl_probe.hdr", Mapping::Angular, (900, 900)),
        ("probes/grace_probe.hdr", Mapping::Angular, (1000, 1000)),
    ];
    for (name, mapping, size) in cases {
        let path = dir.join(name);
        let (env, zeroed) = load(&path, mapping, false).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!((env.width(), env.height()), size, "{name}");
        assert_eq!(zeroed, 0, "{name}");
        assert!(env.has_distribution(), "{name} is black");
        eprintln!(
            "{name}: {}×{}, ∫Y dω = {:.4}, {} bytes",
            env.width(),
            env.height(),
            env.luminance_integral(),
            env.memory_bytes()
        );
    }
    // The quarry's sun: peak luminance about 6.4e4 somewhere in the upper hemisphere.
    let (q, _) = load(&dir.join("quarry_01_1k.hdr"), Mapping::LatLong, false).unwrap_or_else(|e| panic!("{e}"));
    let mut peak: f32 = 0.0;
    for j in 0..256 {
        for i in 0..1024 {
            let uv = glam::Vec2::new((i as f32 + 0.5) / 1024.0, (j as f32 + 0.5) / 512.0);
            if let Some(d) = Mapping::LatLong.uv_to_dir(uv) {
                peak = peak.max(embrace::luminance(q.radiance(d)));
            }
        }
    }
    assert!((3e4..1e5).contains(&peak), "quarry peak {peak}");
}

#[test]
fn dwab_negatives_are_zeroed_by_default_as_sanitizing_would() {
    let Some(dir) = assets() else { return };
    // Blender's DWAB maps undershoot near black: thousands of texels, a negligible share of power.
    let path = dir.join("blender_interior_1k.exr");
    let (env, zeroed) = load(&path, Mapping::LatLong, false).unwrap_or_else(|e| panic!("{e}"));
    let (sanitized, zeroed_too) = load(&path, Mapping::LatLong, true).unwrap_or_else(|e| panic!("{e}"));
    eprintln!("blender_interior_1k.exr: {zeroed} texels zeroed");
    assert!(zeroed > 1000 && zeroed < 20_000, "{zeroed} texels zeroed");
    assert_eq!(zeroed, zeroed_too);
    assert_eq!((env.width(), env.height()), (1024, 512));
    assert_eq!(env.luminance_integral(), sanitized.luminance_integral(), "the same map either way");
    // The studio EXR is DWAB too: it loads either way, with the same count.
    let path = dir.join("blender_studio_1k.exr");
    let (env, zeroed) = load(&path, Mapping::LatLong, false).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(load(&path, Mapping::LatLong, true).map(|l| l.1).ok(), Some(zeroed));
    assert!(env.has_distribution());
    eprintln!("blender_studio_1k.exr: {zeroed} texels zeroed");
}

#[test]
fn cube_map_must_be_4_by_3() {
    let Some(dir) = assets() else { return };
    let path = dir.join("tests/spot1Lux.hdr");
    let msg = input_error(load(&path, Mapping::Cube, false), &path);
    assert!(msg.contains("1024×512") && msg.contains("4:3"), "{msg}");
    let msg = input_error(load(&path, Mapping::Angular, false), &path);
    assert!(msg.contains("square"), "{msg}");
}

#[test]
fn bad_files_are_input_errors_naming_the_file() {
    let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let t = tmp.path();

    let empty = t.join("empty.hdr");
    std::fs::write(&empty, b"").unwrap_or_else(|e| panic!("{e}"));
    assert!(input_error(load(&empty, Mapping::LatLong, false), &empty).contains("empty"));

    let missing = t.join("missing.exr");
    input_error(load(&missing, Mapping::LatLong, false), &missing);

    let unknown = t.join("sky.png");
    std::fs::write(&unknown, b"not really").unwrap_or_else(|e| panic!("{e}"));
    let msg = input_error(load(&unknown, Mapping::LatLong, false), &unknown);
    assert!(msg.contains(".hdr") && msg.contains(".exr"), "{msg}");

    // A Radiance file whose pixel data stops early: header for 64×32, 100 bytes of pixels.
    let truncated = t.join("truncated.hdr");
    let mut bytes = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 32 +X 64\n".to_vec();
    bytes.extend(std::iter::repeat_n(128u8, 100));
    std::fs::write(&truncated, &bytes).unwrap_or_else(|e| panic!("{e}"));
    input_error(load(&truncated, Mapping::LatLong, false), &truncated);

    // A header that ends before its dimensions.
    let headless = t.join("headless.hdr");
    std::fs::write(&headless, b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n").unwrap_or_else(|e| panic!("{e}"));
    input_error(load(&headless, Mapping::LatLong, false), &headless);

    // A well-formed 0×0 Radiance file.
    let zero = t.join("zero.hdr");
    std::fs::write(&zero, b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 0 +X 0\n").unwrap_or_else(|e| panic!("{e}"));
    let msg = input_error(load(&zero, Mapping::LatLong, false), &zero);
    assert!(msg.contains("0×0") || msg.contains("0x0"), "{msg}");

    // An EXR with only a luminance channel.
    use exr::prelude::*;
    let y_only = t.join("luminance.exr");
    let size = (8, 4);
    let channels = AnyChannels::sort(SmallVec::from_vec(vec![AnyChannel::new("Y", FlatSamples::F32(vec![0.5; 32]))]));
    Image::from_layer(Layer::new(size, LayerAttributes::named(""), Encoding::FAST_LOSSLESS, channels))
        .write()
        .to_file(&y_only)
        .unwrap_or_else(|e| panic!("{e}"));
    let msg = input_error(load(&y_only, Mapping::LatLong, false), &y_only);
    assert!(msg.contains("R, G, B") && msg.contains('Y'), "{msg}");

    // NaN and infinite texels: rejected, or zeroed and counted with sanitize.
    let nan = t.join("nan.exr");
    write_rgb_file(&nan, 8, 4, |x, y| match (x, y) {
        (1, 1) => (f32::NAN, 1.0, 1.0),
        (2, 3) => (1.0, f32::INFINITY, 1.0),
        (5, 0) => (-2.0, 1.0, 1.0),
        _ => (1.0, 1.0, 1.0),
    })
    .unwrap_or_else(|e| panic!("{e}"));
    let msg = input_error(load(&nan, Mapping::LatLong, false), &nan);
    assert!(msg.contains("3 of 32 texels"), "{msg}");
    let (env, zeroed) = load(&nan, Mapping::LatLong, true).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(zeroed, 3);
    let uv = glam::Vec2::new(1.5 / 8.0, 1.5 / 4.0);
    let d = Mapping::LatLong.uv_to_dir(uv).unwrap_or_default();
    assert_eq!(env.radiance(d), Rgb::new(0.0, 1.0, 1.0));

    // A half-float RGBA EXR loads (alpha ignored) and a 12×9 one is a valid cube cross.
    let half = t.join("half.exr");
    write_rgba_file(&half, 12, 9, |x, _| {
        (f16::from_f32(x as f32), f16::from_f32(1.0), f16::from_f32(0.25), f16::from_f32(0.0))
    })
    .unwrap_or_else(|e| panic!("{e}"));
    let (env, _) = load(&half, Mapping::Cube, false).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!((env.width(), env.height(), env.mapping()), (12, 9, Mapping::Cube));
    let msg = input_error(Environment::load(&half, Mapping::LatLong, -1.0, 0.0, false), &half);
    assert!(msg.contains("scale"), "{msg}");
}
