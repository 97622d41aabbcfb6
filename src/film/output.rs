//! Image files by name (SPEC section 8): `.exr` OpenEXR, `.png` 8-bit PNG, `.hdr` Radiance RGBE,
//! `.pfm` PFM. Colour images go to PNG through the display transform; data maps (variance, spp)
//! go to PNG as greyscale scaled to their maximum; the other formats hold the linear values.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use super::atomically;
use super::display::DisplayOptions;
use super::metadata::Metadata;
use crate::error::{Error, Result};
use crate::Rgb;

/// An image file format, chosen by the file name's extension (case-insensitive).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// OpenEXR, 32-bit float RGB, linear.
    Exr,
    /// PNG, 8 bits a channel: colour through the display transform, data maps greyscale.
    Png,
    /// Radiance RGBE (.hdr), linear (shared 8-bit exponent: about 1 % precision, no negatives).
    Hdr,
    /// Portable float map, colour ("PF"), rows bottom to top, little-endian, linear.
    Pfm,
}

/// What an unknown or missing extension's error lists.
const SUPPORTED: &str = ".exr (OpenEXR), .png (8-bit sRGB), .hdr (Radiance RGBE) or .pfm (PFM)";

impl Format {
    /// The format `path`'s extension names, if it names one.
    pub fn of(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "exr" => Some(Format::Exr),
            "png" => Some(Format::Png),
            "hdr" => Some(Format::Hdr),
            "pfm" => Some(Format::Pfm),
            _ => None,
        }
    }

    /// [`Format::of`], or the input error "FLAG PATH: …" naming the supported extensions.
    pub fn named(flag: &str, path: &Path) -> Result<Format> {
        Format::of(path).ok_or_else(|| {
            Error::input(format!(
                "{flag} {}: the name must end in {SUPPORTED}, which picks the image format",
                path.display()
            ))
        })
    }
}

/// Checks by name, before anything is rendered, that each image output has a format: `--png`'s
/// must end in .png (never PNG bytes under another format's name), each of `others` (flag, file)
/// in any of the four.
pub fn check_names(png: Option<&Path>, others: &[(&str, Option<&Path>)]) -> Result<()> {
    for (flag, path) in others {
        if let Some(p) = path {
            Format::named(flag, p)?;
        }
    }
    match png {
        Some(p) if Format::of(p) != Some(Format::Png) => Err(Error::input(format!(
            "--png {}: the name must end in .png (-o takes .exr, .png, .hdr or .pfm)",
            p.display()
        ))),
        _ => Ok(()),
    }
}

/// Writes a colour image in the format its name picks; PNG through `display`.
pub fn write_image(path: &Path, width: u32, height: u32, pixels: &[Rgb], display: &DisplayOptions) -> Result<()> {
    match Format::named("-o", path)? {
        Format::Png => write_png(path, width, height, pixels, display),
        f => write_linear(path, f, width, height, pixels),
    }
}

/// Writes a data map (e.g. variance, samples per pixel) in the format its name picks; as PNG,
/// greyscale: round(255 · v / max v) with v the mean of a pixel's three channels (never tone-mapped).
pub fn write_data_map(path: &Path, width: u32, height: u32, values: &[Rgb]) -> Result<()> {
    match Format::named("a data map", path)? {
        Format::Png => write_grey_png(path, width, height, values),
        f => write_linear(path, f, width, height, values),
    }
}

/// Writes linear values as OpenEXR, RGBE or PFM.
fn write_linear(path: &Path, format: Format, width: u32, height: u32, pixels: &[Rgb]) -> Result<()> {
    match format {
        Format::Exr => write_exr(path, width, height, pixels),
        Format::Hdr => write_rgbe(path, width, height, pixels),
        Format::Pfm => write_pfm(path, width, height, pixels),
        Format::Png => Err(Error::internal("write_linear called for a PNG")),
    }
}

/// Writes an 8-bit sRGB PNG: each pixel through [`DisplayOptions::encode`].
pub fn write_png(path: &Path, width: u32, height: u32, pixels: &[Rgb], display: &DisplayOptions) -> Result<()> {
    let bytes: Vec<u8> = pixels.iter().flat_map(|&p| display.encode(p)).collect();
    let img =
        image::RgbImage::from_raw(width, height, bytes).ok_or_else(|| Error::internal("PNG buffer size mismatch"))?;
    atomically(path, |tmp| img.save_with_format(tmp, image::ImageFormat::Png).map_err(|e| e.to_string()))
}

/// Writes a greyscale 8-bit PNG of a data map: round(255 · v / max v) (all black when max v ≤ 0).
fn write_grey_png(path: &Path, width: u32, height: u32, values: &[Rgb]) -> Result<()> {
    let grey: Vec<f32> = values.iter().map(|v| (v.x + v.y + v.z) / 3.0).collect();
    let max = grey.iter().copied().filter(|v| v.is_finite()).fold(0.0f32, f32::max);
    let code = |v: f32| match v {
        _ if max <= 0.0 || v.is_nan() => 0,
        _ => ((v / max).clamp(0.0, 1.0) * 255.0 + 0.5) as u8,
    };
    let img = image::GrayImage::from_raw(width, height, grey.into_iter().map(code).collect())
        .ok_or_else(|| Error::internal("PNG buffer size mismatch"))?;
    atomically(path, |tmp| img.save_with_format(tmp, image::ImageFormat::Png).map_err(|e| e.to_string()))
}

/// Writes an RGB f32 OpenEXR image, its blocks in increasing order so that the same pixels
/// always give the same bytes (exr's default order is the order its threads finish the blocks in).
pub fn write_exr(path: &Path, width: u32, height: u32, pixels: &[Rgb]) -> Result<()> {
    write_exr_with(path, width, height, pixels, &Metadata::default())
}

/// [`write_image`] with `metadata` in the header when the name picks OpenEXR (the other formats
/// hold none).
pub fn write_image_with(
    path: &Path,
    width: u32,
    height: u32,
    pixels: &[Rgb],
    display: &DisplayOptions,
    metadata: &Metadata,
) -> Result<()> {
    match Format::named("-o", path)? {
        Format::Exr => write_exr_with(path, width, height, pixels, metadata),
        _ => write_image(path, width, height, pixels, display),
    }
}

/// [`write_exr`] with `metadata` as header attributes of the image.
pub fn write_exr_with(path: &Path, width: u32, height: u32, pixels: &[Rgb], metadata: &Metadata) -> Result<()> {
    use exr::prelude::{Encoding, Image, LineOrder, SpecificChannels, Vec2, WritableImage};
    let w = width as usize;
    let encoding = Encoding { line_order: LineOrder::Increasing, ..Encoding::FAST_LOSSLESS };
    let channels = SpecificChannels::rgb(|Vec2(x, y): Vec2<usize>| {
        let p: Rgb = pixels[y * w + x];
        (p.x, p.y, p.z)
    });
    let mut image = Image::from_encoded_channels((w, height as usize), encoding, channels);
    image.attributes.other.extend(metadata.to_exr());
    atomically(path, |tmp| image.write().to_file(tmp).map_err(|e| e.to_string()))
}

/// Writes an f32 OpenEXR image of R, G, B and the named `extra` channels (A, `albedo.R`, …) with
/// `metadata` in its header, blocks in increasing order (the same pixels always give the same bytes).
pub fn write_exr_channels(
    path: &Path,
    width: u32,
    height: u32,
    pixels: &[Rgb],
    extra: &[super::aov::Channel],
    metadata: &Metadata,
) -> Result<()> {
    use exr::prelude::{
        AnyChannel, AnyChannels, Encoding, FlatSamples, Image, Layer, LayerAttributes, LineOrder, SmallVec, Text,
        WritableImage,
    };
    let rgb = |c: usize| FlatSamples::F32(pixels.iter().map(|p| p[c]).collect());
    let mut list: SmallVec<[AnyChannel<FlatSamples>; 4]> =
        ["R", "G", "B"].iter().enumerate().map(|(c, n)| AnyChannel::new(*n, rgb(c))).collect();
    for ch in extra {
        let name = Text::new_or_none(&ch.name).ok_or_else(|| Error::internal(format!("channel name {}", ch.name)))?;
        list.push(AnyChannel::new(name, FlatSamples::F32(ch.values.clone())));
    }
    let encoding = Encoding { line_order: LineOrder::Increasing, ..Encoding::FAST_LOSSLESS };
    let layer =
        Layer::new((width as usize, height as usize), LayerAttributes::default(), encoding, AnyChannels::sort(list));
    let mut image = Image::from_layer(layer);
    image.attributes.other.extend(metadata.to_exr());
    atomically(path, |tmp| image.write().to_file(tmp).map_err(|e| e.to_string()))
}

/// Reads the RGB channels of an OpenEXR file as (width, height, row-major pixels).
pub fn read_exr(path: &Path) -> Result<(u32, u32, Vec<Rgb>)> {
    use exr::prelude::read_first_rgba_layer_from_file;
    let image = read_first_rgba_layer_from_file(
        path,
        |res, _| (res.width(), vec![Rgb::ZERO; res.width() * res.height()]),
        |(w, px), pos, (r, g, b, _a): (f32, f32, f32, f32)| px[pos.y() * *w + pos.x()] = Rgb::new(r, g, b),
    )
    .map_err(|e| Error::file(path, format!("cannot read OpenEXR: {e}")))?;
    let size = image.layer_data.size;
    let (_, px) = image.layer_data.channel_data.pixels;
    Ok((size.width() as u32, size.height() as u32, px))
}

/// Writes Radiance RGBE (run-length encoded); RGBE holds no negatives or non-finite values, so
/// those are written as 0.
fn write_rgbe(path: &Path, width: u32, height: u32, pixels: &[Rgb]) -> Result<()> {
    let texels: Vec<image::Rgb<f32>> = pixels
        .iter()
        .map(|p| image::Rgb([p.x, p.y, p.z].map(|c| if c.is_finite() { c.max(0.0) } else { 0.0 })))
        .collect();
    atomically(path, |tmp| {
        let mut f = BufWriter::new(File::create(tmp).map_err(|e| e.to_string())?);
        image::codecs::hdr::HdrEncoder::new(&mut f)
            .encode(&texels, width as usize, height as usize)
            .map_err(|e| e.to_string())?;
        f.flush().map_err(|e| e.to_string())
    })
}

/// Writes a colour PFM: "PF\nW H\n-1.0\n" (a negative scale: little-endian), then the rows from
/// the bottom one up, each pixel three f32.
fn write_pfm(path: &Path, width: u32, height: u32, pixels: &[Rgb]) -> Result<()> {
    let w = width as usize;
    let mut bytes = format!("PF\n{width} {height}\n-1.0\n").into_bytes();
    bytes.reserve(pixels.len() * 12);
    for row in pixels.chunks_exact(w.max(1)).rev() {
        for p in row {
            for c in [p.x, p.y, p.z] {
                bytes.extend(c.to_le_bytes());
            }
        }
    }
    atomically(path, |tmp| std::fs::write(tmp, &bytes).map_err(|e| e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exr_bytes_depend_only_on_the_pixels() {
        // 300×200 is 5×4 tiles of 64², compressed on several threads: written in the order the
        // threads finished, two writes of one image differed in their bytes.
        let dir = tempfile::tempdir().expect("tempdir");
        let (w, h) = (300u32, 200u32);
        let pixels: Vec<Rgb> =
            (0..w * h).map(|i| Rgb::new((i % 97) as f32, (i % 13) as f32 * 0.5, (i / w) as f32)).collect();
        let files: Vec<Vec<u8>> = (0..4)
            .map(|k| {
                let p = dir.path().join(format!("{k}.exr"));
                write_exr(&p, w, h, &pixels).expect("write");
                std::fs::read(&p).expect("read")
            })
            .collect();
        assert!(files.windows(2).all(|f| f[0] == f[1]), "two writes of one image differ");
        let meta = exr::meta::MetaData::read_from_file(dir.path().join("0.exr"), false).expect("meta");
        assert_eq!(meta.headers[0].line_order, exr::meta::attribute::LineOrder::Increasing);
        let (_, _, back) = read_exr(&dir.path().join("0.exr")).expect("read back");
        assert_eq!(back, pixels);
    }

    #[test]
    fn formats_follow_the_extension_in_any_case() {
        for (name, f) in
            [("a.exr", Format::Exr), ("a.PNG", Format::Png), ("b.c.Hdr", Format::Hdr), ("x.pfm", Format::Pfm)]
        {
            assert_eq!(Format::of(Path::new(name)), Some(f), "{name}");
        }
        for name in ["a.txt", "a", "exr", "a.exr.tmp", ".png"] {
            let e = Format::named("-o", Path::new(name)).expect_err(name).to_string();
            assert!(e.contains(name) && e.contains(".pfm") && e.contains("-o"), "{e}");
        }
        assert!(
            check_names(Some(Path::new("p.PNG")), &[("-o", Some(Path::new("o.hdr"))), ("--variance", None)]).is_ok()
        );
        assert!(check_names(Some(Path::new("p.exr")), &[]).is_err(), "--png must name a .png");
        assert!(check_names(None, &[("--spp-map", Some(Path::new("m.tif")))]).is_err());
    }

    #[test]
    fn pfm_rows_go_bottom_up_little_endian() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("a.pfm");
        let px = [Rgb::new(1.0, 2.0, 3.0), Rgb::new(4.0, 5.0, 6.0), Rgb::new(7.0, 8.0, 9.0), Rgb::new(-1.0, 0.5, 0.25)];
        write_image(&p, 2, 2, &px, &DisplayOptions::default()).expect("write");
        let bytes = std::fs::read(&p).expect("read");
        let head = b"PF\n2 2\n-1.0\n";
        assert_eq!(&bytes[..head.len()], head);
        let floats: Vec<f32> =
            bytes[head.len()..].chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
        assert_eq!(floats, [7.0, 8.0, 9.0, -1.0, 0.5, 0.25, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    }

    #[test]
    fn rgbe_reads_back_within_its_precision() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("a.HDR");
        let px: Vec<Rgb> =
            (0..12).map(|i| Rgb::new(i as f32 * 0.37, 100.0 / (i + 1) as f32, 0.001 * i as f32)).collect();
        write_image(&p, 4, 3, &px, &DisplayOptions::default()).expect("write");
        let back = image::open(&p).expect("decode").into_rgb32f();
        assert_eq!(back.dimensions(), (4, 3));
        for (i, (q, p)) in back.pixels().zip(&px).enumerate() {
            let m = p.x.max(p.y).max(p.z);
            for (a, b) in q.0.iter().zip([p.x, p.y, p.z]) {
                // The shared exponent leaves each channel within 1/128 of the largest one.
                assert!((a - b).abs() <= m / 128.0, "pixel {i}: {:?} for {p:?}", q.0);
            }
        }
    }

    #[test]
    fn a_data_map_png_is_grey_and_scaled_to_its_maximum() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("m.png");
        let v = [Rgb::splat(0.0), Rgb::splat(2.0), Rgb::new(1.0, 4.0, 7.0), Rgb::splat(f32::NAN)];
        write_data_map(&p, 2, 2, &v).expect("write");
        let img = image::open(&p).expect("decode");
        assert_eq!(img.color(), image::ColorType::L8);
        assert_eq!(img.into_luma8().into_raw(), [0, 128, 255, 0]);
        let zero = dir.path().join("z.png");
        write_data_map(&zero, 1, 1, &[Rgb::ZERO]).expect("write");
        assert_eq!(image::open(&zero).expect("decode").into_luma8().into_raw(), [0]);
    }
}
