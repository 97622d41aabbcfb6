//! Partial renders: the exact per-pixel sums of a range of sample indices, with what they were
//! rendered from, in a small versioned file of our own ([`format`]); merging parts ([`merge()`]).
//!
//! A part names the hash of the scene's bytes (its external buffers and images included), of
//! the map's bytes (or the uniform sky), and every setting that changes the image ([`Identity`]);
//! parts merge only when all of these agree and their sample ranges do not overlap. Their sums
//! are exact integers ([`crate::film::sums`]), so parts covering 0..N merge to the very sums, and
//! so the very image, of a one-process render of N samples — whatever the split, on or off any
//! block boundary. The same file is a checkpoint: `--resume` continues from it.

pub mod format;
mod identity;
mod merge;

use std::fmt::Write as _;
use std::path::Path;

use serde::{Deserialize, Serialize};

pub use self::identity::{Identity, Source};
pub use self::merge::{merge, Merged};
use crate::error::{Error, Result};
use crate::film::Sums;
use crate::integrator::RayCounts;

/// Sample index ranges `[start, end)`, sorted, disjoint, none empty, adjacent ones joined.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Ranges(pub Vec<(u32, u32)>);

impl Ranges {
    /// The one range `start..end` (none when empty).
    pub fn one(start: u32, end: u32) -> Self {
        Ranges(if start < end { vec![(start, end)] } else { Vec::new() })
    }

    /// Samples per pixel in all ranges.
    pub fn count(&self) -> u64 {
        self.0.iter().map(|&(a, b)| u64::from(b - a)).sum()
    }

    /// True when sorted, disjoint, non-empty and joined (the form every file holds).
    pub fn is_canonical(&self) -> bool {
        self.0.iter().all(|&(a, b)| a < b) && self.0.windows(2).all(|w| w[0].1 < w[1].0)
    }

    /// The union of several sets of ranges that do not overlap, in canonical form.
    pub fn union<'a>(all: impl IntoIterator<Item = &'a Ranges>) -> Ranges {
        let mut v: Vec<(u32, u32)> = all.into_iter().flat_map(|r| r.0.iter().copied()).collect();
        v.sort_unstable();
        let mut out: Vec<(u32, u32)> = Vec::with_capacity(v.len());
        for (a, b) in v {
            match out.last_mut() {
                Some(last) if last.1 >= a => last.1 = last.1.max(b),
                _ => out.push((a, b)),
            }
        }
        Ranges(out)
    }

    /// The gaps between the ranges, from 0 on.
    pub fn gaps(&self) -> Ranges {
        let mut out = Vec::new();
        let mut at = 0;
        for &(a, b) in &self.0 {
            if a > at {
                out.push((at, a));
            }
            at = b;
        }
        Ranges(out)
    }

    /// "0..64, 128..192" ("none" when empty).
    pub fn describe(&self) -> String {
        if self.0.is_empty() {
            return "none".into();
        }
        let mut s = String::new();
        for (i, (a, b)) in self.0.iter().enumerate() {
            let _ = write!(s, "{}{a}..{b}", if i > 0 { ", " } else { "" });
        }
        s
    }
}

/// Rays by kind, as a partial file records them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Rays {
    /// Primary rays.
    pub camera: u64,
    /// Continuation rays.
    pub bounce: u64,
    /// Shadow rays.
    pub shadow: u64,
}

impl From<RayCounts> for Rays {
    fn from(r: RayCounts) -> Self {
        Rays { camera: r.camera, bounce: r.bounce, shadow: r.shadow }
    }
}

impl Rays {
    /// The sum of two counts.
    pub fn plus(self, o: Rays) -> Rays {
        Rays { camera: self.camera + o.camera, bounce: self.bounce + o.bounce, shadow: self.shadow + o.shadow }
    }

    /// All rays.
    pub fn total(&self) -> u64 {
        self.camera + self.bounce + self.shadow
    }
}

/// A partial file's header: what it was rendered from, which samples it holds, what it took.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// Scene, map, settings and version: parts merge only when these agree.
    pub identity: Identity,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// The sampler's name.
    pub sampler: String,
    /// The sample indices present in every pixel.
    pub samples: Ranges,
    /// Fractional bits of the sums ([`crate::film::SUM_BITS`]).
    pub sum_bits: i32,
    /// Fractional bits of the sums of squares ([`crate::film::SQ_BITS`]).
    pub sq_bits: i32,
    /// Samples some value of which saturated.
    pub saturated_samples: u64,
    /// Samples whose radiance was not finite (counted as black).
    pub invalid_samples: u64,
    /// Rays traced to make these sums.
    pub rays: Rays,
    /// Render seconds spent on these sums (all sessions of a resumed render; the sum of a
    /// merge's parts). `--resume … --time T` counts them against T.
    pub seconds_render: f64,
    /// What wrote the file: "render", "checkpoint" or "merge".
    pub written_by: String,
    /// Whether each pixel record is followed by its first-hit AOV sums (`--aov` asked for
    /// albedo, normal, depth or position).
    #[serde(default)]
    pub aov_sums: bool,
}

/// A partial render in memory: its header and its exact sums.
#[derive(Clone, Debug, PartialEq)]
pub struct Partial {
    /// What it is.
    pub header: Header,
    /// The per-pixel sums (`header.saturated_samples` is `sums.saturated`).
    pub sums: Sums,
}

impl Partial {
    /// Reads and checks a partial file (see [`format::read`]).
    pub fn read(path: &Path) -> Result<Partial> {
        format::read(path)
    }

    /// Writes it durably (temporary file, fsync, rename).
    pub fn write(&self, path: &Path) -> Result<()> {
        format::write(path, &self.header, &self.sums)
    }
}

/// Refuses `theirs` (of `b`) as a companion of `ours` (of `a`) unless they are the same render:
/// "b: what: the difference" (`what` e.g. "cannot be merged with a.part").
pub fn check_same_render(ours: &Identity, a: &str, theirs: &Identity, b: &str, what: &str) -> Result<()> {
    match ours.difference(a, theirs, b) {
        None => Ok(()),
        Some(d) => Err(Error::input(format!("{b}: {what}: {d}"))),
    }
}
