//! Prints one digest per image file, equal exactly when two files hold the same image as SPEC
//! section 8 defines it: for OpenEXR, BLAKE3 over every channel's name and sample bits (each
//! layer) and the `embrace.*` header attributes but `embrace.command` and `embrace.seconds`; for
//! any other file, BLAKE3 of its bytes. `scripts/same-images.sh` compares two binaries' renders
//! with it: `cargo run --example image_digest -- [--pixels] FILE...` prints `DIGEST  FILE` lines;
//! `--pixels` leaves the attributes out (for two builds that link other Embree versions).

use std::path::Path;

use anyhow::{Context, Result};
use exr::prelude::{read_all_flat_layers_from_file, FlatSamples};

fn digest(path: &Path, with_attributes: bool) -> Result<String> {
    let mut h = blake3::Hasher::new();
    if embrace::film::Format::of(path) != Some(embrace::film::Format::Exr) {
        h.update(&std::fs::read(path).with_context(|| path.display().to_string())?);
        return Ok(h.finalize().to_hex().to_string());
    }
    let image = read_all_flat_layers_from_file(path).with_context(|| path.display().to_string())?;
    for layer in &image.layer_data {
        let name = layer.attributes.layer_name.as_ref().map(|n| n.to_string()).unwrap_or_default();
        h.update(format!("layer {name} {}x{}\n", layer.size.width(), layer.size.height()).as_bytes());
        for c in &layer.channel_data.list {
            h.update(format!("channel {}\n", c.name).as_bytes());
            let bits: Vec<u32> = match &c.sample_data {
                FlatSamples::F16(v) => v.iter().map(|x| u32::from(x.to_bits())).collect(),
                FlatSamples::F32(v) => v.iter().map(|x| x.to_bits()).collect(),
                FlatSamples::U32(v) => v.clone(),
            };
            for b in bits {
                h.update(&b.to_le_bytes());
            }
        }
    }
    if !with_attributes {
        return Ok(h.finalize().to_hex().to_string());
    }
    let header = embrace::film::metadata::read_header(path)?;
    for (name, value) in header.metadata.sorted() {
        if name != "embrace.command" && name != "embrace.seconds" {
            h.update(format!("{name}={value}\n").as_bytes());
        }
    }
    Ok(h.finalize().to_hex().to_string())
}

fn main() -> Result<()> {
    let args: Vec<std::ffi::OsString> = std::env::args_os().skip(1).collect();
    let pixels = args.iter().any(|a| a == "--pixels");
    for arg in args.iter().filter(|a| *a != "--pixels") {
        let path = Path::new(arg);
        println!("{}  {}", digest(path, !pixels)?, path.display());
    }
    Ok(())
}
