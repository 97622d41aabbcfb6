//! The image: per-pixel means and variances, written in the format the file's name picks
//! ([`output`]; 8-bit colour through the [`display`] transform).
//!
//! Files are written to a temporary name beside the target and renamed into place, so a failed
//! write never leaves a partial output file behind. The exact per-pixel sums an image is made of
//! are in [`sums`].

pub mod aov;
pub mod denoise;
pub mod display;
pub mod metadata;
pub mod output;
pub mod sums;

pub use display::{srgb8, DisplayOptions, Tonemap};
pub use metadata::Metadata;
pub use output::{read_exr, write_exr, Format};
pub use sums::{PixelSum, Sums, SQ_BITS, SUM_BITS};

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::Rgb;

/// A rendered image: the mean of each pixel's samples and the variance of that mean.
#[derive(Clone, Debug, PartialEq)]
pub struct Film {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Row-major pixel means, (0, 0) top-left.
    pub pixels: Vec<Rgb>,
    /// Row-major variance of each pixel's mean: s² / n with s² the unbiased sample variance.
    pub variance: Vec<Rgb>,
}

impl Film {
    /// The pixel at column x, row y.
    pub fn at(&self, x: u32, y: u32) -> Rgb {
        self.pixels[(y * self.width + x) as usize]
    }

    /// Writes the pixel means in the format the name picks (PNG through `display`).
    pub fn write_image(&self, path: &Path, display: &DisplayOptions) -> Result<()> {
        output::write_image(path, self.width, self.height, &self.pixels, display)
    }

    /// [`Film::write_image`] with `metadata` in the header when the name picks OpenEXR.
    pub fn write_image_with(&self, path: &Path, display: &DisplayOptions, metadata: &Metadata) -> Result<()> {
        output::write_image_with(path, self.width, self.height, &self.pixels, display, metadata)
    }

    /// Writes an OpenEXR file of the pixel means (RGB, 32-bit float).
    pub fn write_exr(&self, path: &Path) -> Result<()> {
        write_exr(path, self.width, self.height, &self.pixels)
    }

    /// Writes the per-pixel variance of the mean as a data map (greyscale when PNG).
    pub fn write_variance(&self, path: &Path) -> Result<()> {
        output::write_data_map(path, self.width, self.height, &self.variance)
    }

    /// Writes an 8-bit sRGB PNG of the pixel means through `display`, whatever the name.
    pub fn write_png(&self, path: &Path, display: &DisplayOptions) -> Result<()> {
        output::write_png(path, self.width, self.height, &self.pixels, display)
    }
}

/// Checks before a long render that `path` can be created, so a bad `-o` fails fast (exit 2).
pub fn check_writable(path: &Path) -> Result<()> {
    if path.is_dir() {
        return Err(Error::file(path, "cannot write output: it is a folder"));
    }
    let tmp = temp_name(path);
    File::create(&tmp).map_err(|e| Error::file(path, format!("cannot write output: {e}")))?;
    let _ = std::fs::remove_file(&tmp);
    Ok(())
}

/// [`check_writable`] for each of a command's output files, which must also be distinct.
pub fn check_outputs(paths: &[&Path]) -> Result<()> {
    for (i, p) in paths.iter().enumerate() {
        if paths[..i].contains(p) {
            return Err(Error::file(p, "named as two different outputs"));
        }
        check_writable(p)?;
    }
    Ok(())
}

/// The output files a command has written so far: removed again when it is dropped before
/// [`Written::keep`], so that a command failing half-way leaves no partial output (SPEC section 6).
#[derive(Default)]
pub struct Written(Vec<PathBuf>);

impl Written {
    /// Records `path` once `result` (its write) has succeeded; passes an error on.
    pub fn add(&mut self, path: &Path, result: Result<()>) -> Result<()> {
        result?;
        self.0.push(path.to_owned());
        Ok(())
    }

    /// The command succeeded: keep every file.
    pub fn keep(mut self) {
        self.0.clear();
    }
}

impl Drop for Written {
    fn drop(&mut self) {
        for p in &self.0 {
            let _ = std::fs::remove_file(p);
        }
    }
}

fn temp_name(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.embrace-tmp"))
}

/// Writes through `write(tmp)` and renames into place; removes the temporary on any failure.
fn atomically(path: &Path, write: impl FnOnce(&Path) -> std::result::Result<(), String>) -> Result<()> {
    let tmp = temp_name(path);
    let result = write(&tmp).and_then(|()| std::fs::rename(&tmp, path).map_err(|e| e.to_string()));
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::file(path, format!("cannot write output: {e}")));
    }
    Ok(())
}

/// Writes through `write(file)` to a temporary file beside `path`, flushes it to the disk (fsync),
/// renames it into place and syncs the folder: a crash at any moment leaves either the old file
/// or the whole new one (checkpoints rely on it).
pub fn write_durably(path: &Path, write: impl FnOnce(&mut BufWriter<File>) -> std::io::Result<()>) -> Result<()> {
    atomically(path, |tmp| {
        let mut f = BufWriter::new(File::create(tmp).map_err(|e| e.to_string())?);
        write(&mut f).and_then(|()| f.flush()).map_err(|e| e.to_string())?;
        f.get_ref().sync_all().map_err(|e| e.to_string())
    })?;
    // The rename itself is durable once the folder is synced (best effort: not every file system
    // lets a folder be opened).
    if let Some(dir) = path.parent().map(|d| if d.as_os_str().is_empty() { Path::new(".") } else { d }) {
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
    }
    Ok(())
}

/// Writes `value` as pretty JSON to `path` (atomically).
pub fn write_json(path: &Path, value: &serde_json::Value) -> Result<()> {
    atomically(path, |tmp| {
        let mut f = BufWriter::new(File::create(tmp).map_err(|e| e.to_string())?);
        serde_json::to_writer_pretty(&mut f, value).map_err(|e| e.to_string())?;
        // An explicit flush: dropping a BufWriter would swallow a failed final write.
        f.flush().map_err(|e| e.to_string())
    })
}

/// Writes `bytes` to `path` (atomically).
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    atomically(path, |tmp| std::fs::write(tmp, bytes).map_err(|e| e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn written_files_go_unless_kept() {
        let dir = tempfile::tempdir().expect("tempdir");
        let (a, b) = (dir.path().join("a.json"), dir.path().join("b.json"));
        let mut w = Written::default();
        w.add(&a, write_json(&a, &serde_json::json!(1))).expect("a");
        let failed = w.add(&b, Err(Error::input("the second write failed")));
        assert!(failed.is_err() && a.exists());
        drop(w);
        assert!(!a.exists(), "a command that fails half-way leaves no output");
        let mut w = Written::default();
        w.add(&a, write_json(&a, &serde_json::json!(2))).expect("a");
        w.keep();
        assert!(a.exists(), "a finished command keeps its output");
    }
}
