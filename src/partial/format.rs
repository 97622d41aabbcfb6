//! The partial file, version 3: little-endian, fixed-width, checked end to end.
//!
//! ```text
//! bytes 0..8     magic "EMBRPART"
//! 8..12          format version, u32 (3)
//! 12..16         header length H, u32
//! 16..16+H       header, UTF-8 JSON (super::Header)
//! then           width × height pixel records, row-major, PIXEL_BYTES (120) each:
//!                sum[3] as i128, sum of squares[3] as i128, sum of luminance squares as
//!                i128, sample count as u32 (per pixel: adaptive renders stop pixels apart),
//!                camera-ray hits as u32 (the alpha channel); when the header's `aov_sums`
//!                is true, each followed by AOV_BYTES (160): the first-hit sums of albedo[3],
//!                normal[3], depth, position[3] as i128 (crate::film::aov::AovSum)
//! last 32        BLAKE3 of every byte before it
//! ```
//!
//! A file whose length does not match its header is truncated (or has something appended); one
//! whose checksum does not match is corrupt: either is refused naming the file (exit 2). A file of
//! an earlier version (2: no hits, no AOVs) is refused too, saying to render it again.

use std::fs::File;
use std::io::{BufReader, Read, Write};
use std::path::Path;

use super::{Header, Partial};
use crate::error::{Error, Result};
use crate::film::aov::{AovSum, AOV_VALUES};
use crate::film::{self, PixelSum, Sums, SQ_BITS, SUM_BITS};
use crate::integrator::MAX_PIXELS;

/// The first eight bytes of every partial file.
pub const MAGIC: &[u8; 8] = b"EMBRPART";
/// The format version this embrace writes and reads.
pub const VERSION: u32 = 3;
/// Bytes of one pixel record.
pub const PIXEL_BYTES: usize = 120;
/// Bytes of one pixel's first-hit AOV sums, after its record when the header says so.
pub const AOV_BYTES: usize = 16 * AOV_VALUES;
const FIXED: usize = 16;
const CHECKSUM: usize = 32;
/// A header longer than this is not one of ours.
const MAX_HEADER: usize = 1 << 20;
/// Pixels encoded or decoded per chunk (about 400 kB).
const CHUNK: usize = 4096;

/// Writes `header` and `sums` to `path` durably ([`film::write_durably`]).
pub fn write(path: &Path, header: &Header, sums: &Sums) -> Result<()> {
    let json = serde_json::to_vec(header).map_err(Error::internal)?;
    film::write_durably(path, |f| {
        let mut h = blake3::Hasher::new();
        let mut put = |f: &mut dyn Write, bytes: &[u8]| {
            h.update(bytes);
            f.write_all(bytes)
        };
        put(f, MAGIC)?;
        put(f, &VERSION.to_le_bytes())?;
        put(f, &(json.len() as u32).to_le_bytes())?;
        put(f, &json)?;
        let mut buf = Vec::with_capacity(CHUNK * (PIXEL_BYTES + AOV_BYTES));
        for (k, chunk) in sums.pixels.chunks(CHUNK).enumerate() {
            buf.clear();
            for (j, p) in chunk.iter().enumerate() {
                encode(p, &mut buf);
                if header.aov_sums {
                    let a = sums.aov.get(k * CHUNK + j).copied().unwrap_or_default();
                    a.values().iter().for_each(|v| buf.extend_from_slice(&v.to_le_bytes()));
                }
            }
            put(f, &buf)?;
        }
        f.write_all(h.finalize().as_bytes())
    })
}

fn encode(p: &PixelSum, out: &mut Vec<u8>) {
    for v in p.sum.iter().chain(&p.sq).chain([&p.lum_sq]) {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(&p.count.to_le_bytes());
    out.extend_from_slice(&p.hits.to_le_bytes());
}

fn decode(b: &[u8]) -> PixelSum {
    let word = |i: usize| i128::from_le_bytes(b[16 * i..16 * i + 16].try_into().unwrap_or([0; 16]));
    PixelSum {
        sum: [word(0), word(1), word(2)],
        sq: [word(3), word(4), word(5)],
        lum_sq: word(6),
        count: u32::from_le_bytes(b[112..116].try_into().unwrap_or([0; 4])),
        hits: u32::from_le_bytes(b[116..120].try_into().unwrap_or([0; 4])),
    }
}

fn decode_aov(b: &[u8]) -> AovSum {
    AovSum::from_values(std::array::from_fn(|i| {
        i128::from_le_bytes(b[16 * i..16 * i + 16].try_into().unwrap_or([0; 16]))
    }))
}

/// An open partial file whose header has been read and checked against the file's length.
pub struct Opened {
    /// The header.
    pub header: Header,
    /// Bytes of the whole file.
    pub len: u64,
    reader: BufReader<File>,
    hasher: blake3::Hasher,
}

/// Opens `path` and reads its header: refuses a file that is not a partial, of another format
/// version, another fixed-point scale, a bad header, or whose length does not match it.
pub fn open(path: &Path) -> Result<Opened> {
    let bad = |what: String| Error::file(path, what);
    let file = File::open(path).map_err(|e| bad(format!("cannot read partial file: {e}")))?;
    let len = file.metadata().map_err(|e| bad(format!("cannot read partial file: {e}")))?.len();
    let mut reader = BufReader::with_capacity(1 << 20, file);
    let mut fixed = [0u8; FIXED];
    read_exact(&mut reader, &mut fixed, path, len)?;
    if &fixed[..8] != MAGIC {
        return Err(bad("not an embrace partial file (no EMBRPART magic)".into()));
    }
    let version = u32::from_le_bytes([fixed[8], fixed[9], fixed[10], fixed[11]]);
    if version != VERSION {
        let again = if version < VERSION { " (render it again: earlier versions hold no alpha)" } else { "" };
        return Err(bad(format!("partial file format version {version}; this embrace reads version {VERSION}{again}")));
    }
    let header_len = u32::from_le_bytes([fixed[12], fixed[13], fixed[14], fixed[15]]) as usize;
    if header_len > MAX_HEADER {
        return Err(bad(format!("corrupt partial file: a header of {header_len} bytes")));
    }
    let mut json = vec![0u8; header_len];
    read_exact(&mut reader, &mut json, path, len)?;
    let header: Header =
        serde_json::from_slice(&json).map_err(|e| bad(format!("corrupt partial file: its header: {e}")))?;
    check_header(&header).map_err(bad)?;
    let pixels = u64::from(header.width) * u64::from(header.height);
    let expected = (FIXED + header_len + CHECKSUM) as u64 + pixels * record_bytes(&header) as u64;
    if len < expected {
        return Err(bad(format!(
            "truncated partial file: {len} bytes, a {}×{} partial has {expected}",
            header.width, header.height
        )));
    }
    if len > expected {
        return Err(bad(format!(
            "corrupt partial file: {len} bytes, a {}×{} partial has {expected}",
            header.width, header.height
        )));
    }
    let mut hasher = blake3::Hasher::new();
    hasher.update(&fixed);
    hasher.update(&json);
    Ok(Opened { header, len, reader, hasher })
}

/// Bytes a pixel takes in a file of `header`.
fn record_bytes(header: &Header) -> usize {
    PIXEL_BYTES + if header.aov_sums { AOV_BYTES } else { 0 }
}

/// What a header must say for its pixels to be read.
fn check_header(h: &Header) -> std::result::Result<(), String> {
    if h.width == 0 || h.height == 0 || u64::from(h.width) * u64::from(h.height) > MAX_PIXELS {
        return Err(format!("corrupt partial file: an image of {}×{}", h.width, h.height));
    }
    if (h.sum_bits, h.sq_bits) != (SUM_BITS, SQ_BITS) {
        return Err(format!(
            "sums at 2^-{} and 2^-{}; this embrace keeps them at 2^-{SUM_BITS} and 2^-{SQ_BITS}",
            h.sum_bits, h.sq_bits
        ));
    }
    if !h.samples.is_canonical() {
        return Err(format!("corrupt partial file: sample ranges {:?}", h.samples.0));
    }
    if h.identity.hash != h.identity.compute_hash() {
        return Err("corrupt partial file: its identity does not match its hash".into());
    }
    if h.identity.first_hit_sums()? != h.aov_sums {
        return Err("corrupt partial file: its AOV sums do not match its aov setting".into());
    }
    Ok(())
}

fn read_exact(r: &mut impl Read, buf: &mut [u8], path: &Path, len: u64) -> Result<()> {
    r.read_exact(buf).map_err(|e| match e.kind() {
        std::io::ErrorKind::UnexpectedEof => Error::file(path, format!("truncated partial file ({len} bytes)")),
        _ => Error::file(path, format!("cannot read partial file: {e}")),
    })
}

impl Opened {
    /// Reads every pixel, checks the checksum and hands `each(index, pixel, AOV sums)` the pixels
    /// in row-major order (the AOV sums where the file holds them); `progress(bytes)` is told
    /// the bytes read so far. A pixel holding more samples (or hits) than the header's ranges is
    /// refused.
    pub fn pixels(
        mut self,
        path: &Path,
        mut each: impl FnMut(usize, &PixelSum, Option<&AovSum>),
        progress: &mut dyn FnMut(u64),
    ) -> Result<Header> {
        let n = self.header.width as usize * self.header.height as usize;
        let most = self.header.samples.count();
        let record = record_bytes(&self.header);
        let mut buf = vec![0u8; CHUNK * record];
        let mut read = (self.len as usize - n * record - CHECKSUM) as u64;
        let mut i = 0;
        let mut too_many = None;
        while i < n {
            let k = CHUNK.min(n - i);
            let chunk = &mut buf[..k * record];
            read_exact(&mut self.reader, chunk, path, self.len)?;
            self.hasher.update(chunk);
            for rec in chunk.chunks_exact(record) {
                let p = decode(rec);
                if (u64::from(p.count) > most || p.hits > p.count) && too_many.is_none() {
                    too_many = Some((i, p.count));
                }
                let aov = self.header.aov_sums.then(|| decode_aov(&rec[PIXEL_BYTES..]));
                each(i, &p, aov.as_ref());
                i += 1;
            }
            read += chunk.len() as u64;
            progress(read);
        }
        let mut sum = [0u8; CHECKSUM];
        read_exact(&mut self.reader, &mut sum, path, self.len)?;
        if self.hasher.finalize().as_bytes() != &sum {
            return Err(Error::file(path, "corrupt partial file: its checksum does not match its contents"));
        }
        if let Some((i, count)) = too_many {
            return Err(Error::file(
                path,
                format!("corrupt partial file: pixel {i} holds {count} samples of {most} (or more hits than samples)"),
            ));
        }
        Ok(self.header)
    }
}

/// Reads and checks a whole partial file.
pub fn read(path: &Path) -> Result<Partial> {
    let opened = open(path)?;
    let (w, h) = (opened.header.width, opened.header.height);
    let mut sums = if opened.header.aov_sums { Sums::with_aov(w, h) } else { Sums::new(w, h) };
    sums.saturated = opened.header.saturated_samples;
    let header = opened.pixels(
        path,
        |i, p, a| {
            sums.pixels[i] = *p;
            if let Some(a) = a {
                sums.aov[i] = *a;
            }
        },
        &mut |_| {},
    )?;
    Ok(Partial { header, sums })
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use super::super::{Identity, Ranges, Rays, Source};
    use super::*;
    use crate::Rgb;

    fn partial(w: u32, h: u32) -> Partial {
        let id = Identity::new(
            "test".into(),
            Source { file: "s.glb".into(), blake3: "00".into() },
            None,
            BTreeMap::from([("seed".to_string(), serde_json::json!(1))]),
        );
        let mut sums = Sums::new(w, h);
        for (i, p) in sums.pixels.iter_mut().enumerate() {
            for k in 0..3 {
                p.add(Rgb::new(i as f32, k as f32 * 0.5, -1.25e-3));
            }
        }
        let header = Header {
            identity: id,
            width: w,
            height: h,
            sampler: "sobol".into(),
            samples: Ranges::one(4, 7),
            sum_bits: SUM_BITS,
            sq_bits: SQ_BITS,
            saturated_samples: 0,
            invalid_samples: 0,
            rays: Rays::default(),
            seconds_render: 0.5,
            written_by: "render".into(),
            aov_sums: false,
        };
        Partial { header, sums }
    }

    #[test]
    fn round_trips_and_is_120_bytes_a_pixel() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("a.part");
        let part = partial(5, 3);
        part.write(&p).expect("write");
        assert_eq!(Partial::read(&p).expect("read"), part);
        let len = std::fs::metadata(&p).expect("meta").len() as usize;
        let json = serde_json::to_vec(&part.header).expect("json").len();
        assert_eq!(len, FIXED + json + 15 * PIXEL_BYTES + CHECKSUM);
    }

    #[test]
    fn aov_sums_round_trip_after_each_record() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("a.part");
        let mut part = partial(3, 2);
        part.header.aov_sums = true;
        let id = &part.header.identity;
        let mut settings = id.settings.clone();
        settings.insert("aov".into(), serde_json::json!(["albedo", "spp"]));
        part.header.identity = Identity::new(id.embrace.clone(), id.scene.clone(), None, settings);
        part.sums.aov =
            (0..6).map(|i| AovSum::from_values(std::array::from_fn(|k| (i * 100 + k as i128 - 7) << 60))).collect();
        part.sums.pixels.iter_mut().for_each(|p| p.hits = 2);
        part.write(&p).expect("write");
        assert_eq!(Partial::read(&p).expect("read"), part);
        let len = std::fs::metadata(&p).expect("meta").len() as usize;
        let json = serde_json::to_vec(&part.header).expect("json").len();
        assert_eq!(len, FIXED + json + 6 * (PIXEL_BYTES + AOV_BYTES) + CHECKSUM);
        // A header whose AOV sums do not match its aov setting is refused.
        part.header.aov_sums = false;
        part.write(&p).expect("write");
        let e = Partial::read(&p).expect_err("mismatch").to_string();
        assert!(e.contains("AOV sums"), "{e}");
    }

    #[test]
    fn an_earlier_version_is_refused_with_a_clear_message() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("a.part");
        partial(2, 2).write(&p).expect("write");
        let mut bytes = std::fs::read(&p).expect("read");
        bytes[8..12].copy_from_slice(&2u32.to_le_bytes());
        std::fs::write(&p, &bytes).expect("write");
        let e = Partial::read(&p).expect_err("version 2").to_string();
        assert!(e.contains("version 2") && e.contains("render it again"), "{e}");
    }

    #[test]
    fn every_truncation_and_every_flipped_byte_is_refused() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("a.part");
        partial(2, 2).write(&p).expect("write");
        let bytes = std::fs::read(&p).expect("read");
        let q = dir.path().join("b.part");
        for cut in 0..bytes.len() {
            std::fs::write(&q, &bytes[..cut]).expect("write");
            let e = Partial::read(&q).expect_err("a truncated file must be refused");
            assert!(matches!(e, Error::Input(_)) && e.to_string().contains("b.part"), "cut {cut}: {e}");
        }
        for i in 0..bytes.len() {
            let mut b = bytes.clone();
            b[i] ^= 0x10;
            std::fs::write(&q, &b).expect("write");
            let e = Partial::read(&q).expect_err("a corrupt file must be refused");
            assert!(matches!(e, Error::Input(_)), "byte {i}: {e}");
        }
        let mut longer = bytes.clone();
        longer.push(0);
        std::fs::write(&q, &longer).expect("write");
        assert!(Partial::read(&q).is_err());
    }
}
