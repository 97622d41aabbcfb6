//! Reading environment images: Radiance `.hdr` (RGBE, via `image`) and OpenEXR (via `exr`).
//!
//! Every failure is an [`Error::Input`] naming the file, because a bad map is the user's input,
//! and the CLI turns that into exit 2 with that one line. That includes a panic inside a decoder
//! on a malformed file, caught here ([`catch_input`]); so that it happens on this thread, OpenEXR
//! blocks are decompressed on this thread too, not on `exr`'s own pool, whose worker threads
//! would abort the process on a panic.

use crate::error::{catch_input, Error, Result};
use crate::Rgb;
use std::io::BufReader;
use std::path::Path;

/// Extensions we read, as listed in error messages.
pub const SUPPORTED_EXTENSIONS: [&str; 2] = ["hdr", "exr"];

/// The largest map accepted, in texels (16384 × 8192): a corrupt header must not make us try to
/// allocate tens of gigabytes, which would abort instead of failing cleanly.
pub const MAX_TEXELS: u64 = 1 << 27;

/// A decoded image: `texels[row * width + column]`, row 0 at the top, linear RGB.
#[derive(Clone, Debug)]
pub struct Image {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Row-major texels, `width * height` of them.
    pub texels: Vec<Rgb>,
}

/// Reads `path` by its extension (`.hdr` or `.exr`, case-insensitive) without judging texel values.
///
/// Errors (all naming the file): unreadable or empty file, unknown extension, a decoder failure
/// (truncated data included), no R/G/B channels, a 0×0 or oversized image.
pub fn read_image(path: &Path) -> Result<Image> {
    let ext = path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()).unwrap_or_default();
    if !SUPPORTED_EXTENSIONS.contains(&ext.as_str()) {
        return Err(Error::file(
            path,
            format!(
                "unsupported environment map format '.{ext}' (supported: {})",
                SUPPORTED_EXTENSIONS.map(|e| format!(".{e}")).join(", ")
            ),
        ));
    }
    let meta = std::fs::metadata(path).map_err(|e| Error::file(path, format!("cannot open: {e}")))?;
    if meta.is_dir() {
        return Err(Error::file(path, "is a directory, not an image"));
    }
    if meta.len() == 0 {
        return Err(Error::file(path, "file is empty"));
    }
    let image = if ext == "hdr" {
        catch_input(path, "not a readable Radiance .hdr file", || read_hdr(path))?
    } else {
        catch_input(path, "not a readable OpenEXR file", || read_exr(path))?
    };
    if image.width == 0 || image.height == 0 {
        return Err(Error::file(path, format!("image has no texels ({}×{})", image.width, image.height)));
    }
    Ok(image)
}

fn check_size(path: &Path, width: u64, height: u64) -> Result<()> {
    if width.saturating_mul(height) > MAX_TEXELS {
        return Err(Error::file(
            path,
            format!("image is {width}×{height}, larger than the {MAX_TEXELS} texels supported"),
        ));
    }
    Ok(())
}

fn read_hdr(path: &Path) -> Result<Image> {
    use image::ImageDecoder;
    let file = std::fs::File::open(path).map_err(|e| Error::file(path, format!("cannot open: {e}")))?;
    let decoder = image::codecs::hdr::HdrDecoder::new(BufReader::new(file))
        .map_err(|e| Error::file(path, format!("not a readable Radiance .hdr file: {e}")))?;
    let (w, h) = decoder.dimensions();
    check_size(path, w as u64, h as u64)?;
    if w == 0 || h == 0 {
        return Ok(Image { width: w as usize, height: h as usize, texels: Vec::new() });
    }
    let img = image::DynamicImage::from_decoder(decoder)
        .map_err(|e| Error::file(path, format!("cannot decode Radiance .hdr data (truncated?): {e}")))?
        .into_rgb32f();
    let texels = img.pixels().map(|p| Rgb::new(p.0[0], p.0[1], p.0[2])).collect();
    Ok(Image { width: w as usize, height: h as usize, texels })
}

fn read_exr(path: &Path) -> Result<Image> {
    // Look at the headers first so that a file without colour channels gets a message that says so,
    // rather than the decoder's generic complaint.
    let meta = exr::meta::MetaData::read_from_file(path, false)
        .map_err(|e| Error::file(path, format!("not a readable OpenEXR file: {e}")))?;
    let has_rgb = meta.headers.iter().any(|h| {
        ["R", "G", "B"].iter().all(|want| h.channels.list.iter().any(|c| c.name.to_string().eq_ignore_ascii_case(want)))
    });
    if !has_rgb {
        let found: Vec<String> =
            meta.headers.iter().flat_map(|h| h.channels.list.iter().map(|c| c.name.to_string())).collect();
        return Err(Error::file(
            path,
            format!(
                "OpenEXR file has no R, G, B channels (found: {})",
                if found.is_empty() { "none".to_string() } else { found.join(", ") }
            ),
        ));
    }
    for h in meta.headers.iter() {
        check_size(path, h.layer_size.0 as u64, h.layer_size.1 as u64)?;
    }
    use exr::prelude::traits::{ReadChannels as _, ReadLayers as _};
    let image = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .rgba_channels(
            |size, _| Image { width: size.0, height: size.1, texels: vec![Rgb::ZERO; size.0 * size.1] },
            // Alpha is ignored: an environment is radiance, not a layer to composite.
            |img: &mut Image, pos, (r, g, b, _a): (f32, f32, f32, f32)| {
                let i = pos.1 * img.width + pos.0;
                if let Some(t) = img.texels.get_mut(i) {
                    *t = Rgb::new(r, g, b);
                }
            },
        )
        .first_valid_layer()
        .all_attributes()
        .non_parallel()
        .from_file(path)
        .map_err(|e| Error::file(path, format!("cannot decode OpenEXR data: {e}")))?;
    Ok(image.layer_data.channel_data.pixels)
}

/// The share of a map's power that its negative texels may carry and still be zeroed without
/// `--env-sanitize`: lossy EXR compression (DWAB, as Blender's own maps use) undershoots near
/// black by far less, while a map with real negative content carries far more.
pub const NEGATIVE_POWER_TOLERANCE: f64 = 1e-3;

/// Counts texels with a negative or non-finite channel and sets those channels to 0 (a DWAB
/// undershoot of −0.003 becomes 0, not a black dot), returning the count, when `sanitize` is
/// set or when every such texel is finite and their negative luminance sums to at most
/// [`NEGATIVE_POWER_TOLERANCE`] of the positive (texel sums, each texel alike); otherwise a
/// count > 0 is an input error naming `what` (the file, or "environment map").
pub fn check_texels(texels: &mut [Rgb], width: usize, sanitize: bool, what: &str) -> Result<usize> {
    let bad = |c: f32| !c.is_finite() || c < 0.0;
    let mut count = 0usize;
    let mut first: Option<(usize, Rgb)> = None;
    let (mut positive, mut negative, mut finite) = (0f64, 0f64, true);
    for (i, t) in texels.iter().enumerate() {
        positive += f64::from(crate::luminance(t.max(Rgb::ZERO)));
        if bad(t.x) || bad(t.y) || bad(t.z) {
            count += 1;
            first.get_or_insert((i, *t));
            finite &= t.is_finite();
            negative -= f64::from(crate::luminance(t.min(Rgb::ZERO)));
        }
    }
    let slight = finite && negative <= NEGATIVE_POWER_TOLERANCE * positive;
    if count > 0 && !sanitize && !slight {
        let (i, t) = first.unwrap_or((0, Rgb::ZERO));
        let w = width.max(1);
        return Err(Error::input(format!(
            "{what}: {count} of {} texels are negative or not finite (first at column {}, row {}: \
             ({}, {}, {})); --env-sanitize zeroes them",
            texels.len(),
            i % w,
            i / w,
            t.x,
            t.y,
            t.z
        )));
    }
    for t in texels.iter_mut().filter(|t| bad(t.x) || bad(t.y) || bad(t.z)) {
        for c in [&mut t.x, &mut t.y, &mut t.z] {
            if bad(*c) {
                *c = 0.0;
            }
        }
    }
    Ok(count)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn check_texels_counts_and_zeroes() {
        let mut t = vec![Rgb::ONE, Rgb::new(f32::NAN, 1.0, 1.0), Rgb::new(-0.5, 2.0, f32::INFINITY), Rgb::ZERO];
        let e = check_texels(&mut t.clone(), 2, false, "m.hdr");
        let msg = e.err().map(|e| e.to_string()).unwrap_or_default();
        assert!(msg.starts_with("m.hdr: 2 of 4 texels"), "{msg}");
        assert!(msg.contains("column 1, row 0"), "{msg}");
        assert_eq!(check_texels(&mut t, 2, true, "m.hdr").ok(), Some(2));
        assert_eq!(t[1], Rgb::new(0.0, 1.0, 1.0));
        assert_eq!(t[2], Rgb::new(0.0, 2.0, 0.0));
        assert_eq!(check_texels(&mut t, 2, false, "m.hdr").ok(), Some(0));
    }

    #[test]
    fn slightly_negative_texels_are_zeroed_and_more_refused() {
        // About 998.3 of positive luminance: 0.9 of negative is within 1e-3 of it, 1.1 is not.
        let mut t = vec![Rgb::ONE; 1000];
        t[3] = Rgb::splat(-0.4);
        t[7] = Rgb::new(1.0, -0.5 / 0.7152, 1.0);
        assert_eq!(check_texels(&mut t.clone(), 10, false, "m.exr").ok(), Some(2));
        let mut zeroed = t.clone();
        check_texels(&mut zeroed, 10, false, "m.exr").ok();
        assert_eq!((zeroed[3], zeroed[7]), (Rgb::ZERO, Rgb::new(1.0, 0.0, 1.0)));
        // A little more than the tolerance, or any non-finite texel, is refused.
        t[9] = Rgb::splat(-0.2);
        assert!(check_texels(&mut t.clone(), 10, false, "m.exr").is_err());
        assert_eq!(check_texels(&mut t.clone(), 10, true, "m.exr").ok(), Some(3));
        let mut nan = vec![Rgb::ONE; 1000];
        nan[0] = Rgb::new(f32::NAN, 1.0, 1.0);
        assert!(check_texels(&mut nan, 10, false, "m.exr").is_err());
    }

    #[test]
    fn unknown_extension_lists_supported() {
        let msg = read_image(Path::new("sky.png")).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(msg.starts_with("sky.png:") && msg.contains(".hdr") && msg.contains(".exr"), "{msg}");
    }
}
