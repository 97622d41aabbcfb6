//! `embrace merge`: the exact sums of several parts of one render added up.

use std::path::PathBuf;

use super::format;
use super::{check_same_render, Header, Partial, Ranges};
use crate::error::{Error, Result};
use crate::film::Sums;

/// A merge's result: the merged partial and what went into it.
pub struct Merged {
    /// The sums of all parts, with a header naming the union of their ranges.
    pub partial: Partial,
    /// Each part's file and sample ranges, in the order given.
    pub parts: Vec<(PathBuf, Ranges)>,
}

/// Adds up the parts in `paths`. Every header is read and checked first (same render, no overlap,
/// lengths that match), so that a refusal costs no pixel reading; then each part's pixels are
/// read, checksummed and added. `progress(done, total)` counts bytes read.
pub fn merge(paths: &[PathBuf], progress: &mut dyn FnMut(u64, u64)) -> Result<Merged> {
    let Some(first_path) = paths.first() else {
        return Err(Error::input("merge: name at least one partial file"));
    };
    let mut opened = Vec::with_capacity(paths.len());
    for p in paths {
        opened.push(format::open(p)?);
    }
    let first = opened[0].header.clone();
    let a = first_path.display().to_string();
    for (o, p) in opened.iter().zip(paths).skip(1) {
        let what = format!("cannot be merged with {a}");
        check_same_render(&first.identity, &a, &o.header.identity, &p.display().to_string(), &what)?;
    }
    check_overlap(paths, &opened.iter().map(|o| &o.header).collect::<Vec<_>>())?;

    let total: u64 = opened.iter().map(|o| o.len).sum();
    let mut done_before = 0u64;
    let mut sums =
        if first.aov_sums { Sums::with_aov(first.width, first.height) } else { Sums::new(first.width, first.height) };
    let mut parts = Vec::with_capacity(paths.len());
    let (mut invalid, mut seconds, mut rays) = (0u64, 0.0f64, super::Rays::default());
    for (o, p) in opened.into_iter().zip(paths) {
        let len = o.len;
        sums.saturated += o.header.saturated_samples;
        let header = o.pixels(
            p,
            |i, px, aov| {
                sums.saturated += u64::from(sums.pixels[i].merge(px));
                if let (Some(a), Some(s)) = (aov, sums.aov.get_mut(i)) {
                    s.merge(a);
                }
            },
            &mut |bytes| progress(done_before + bytes, total),
        )?;
        done_before += len;
        invalid += header.invalid_samples;
        seconds += header.seconds_render;
        rays = rays.plus(header.rays);
        parts.push((p.clone(), header.samples));
    }
    let header = Header {
        samples: Ranges::union(parts.iter().map(|(_, r)| r)),
        saturated_samples: sums.saturated,
        invalid_samples: invalid,
        rays,
        seconds_render: seconds,
        written_by: "merge".into(),
        ..first
    };
    Ok(Merged { partial: Partial { header, sums }, parts })
}

/// Refuses two parts that hold a sample index in common, naming both and the samples.
fn check_overlap(paths: &[PathBuf], headers: &[&Header]) -> Result<()> {
    let mut all: Vec<(u32, u32, usize)> =
        headers.iter().enumerate().flat_map(|(i, h)| h.samples.0.iter().map(move |&(a, b)| (a, b, i))).collect();
    all.sort_unstable();
    for w in all.windows(2) {
        let ((a0, b0, i), (a1, b1, j)) = (w[0], w[1]);
        if a1 < b0 {
            let what = if paths[i] == paths[j] {
                format!("{} is named twice", paths[i].display())
            } else {
                format!("{} and {} overlap", paths[i].display(), paths[j].display())
            };
            return Err(Error::input(format!(
                "merge: {what}: both hold samples {}..{} (parts must hold disjoint sample ranges)",
                a1.max(a0),
                b0.min(b1)
            )));
        }
    }
    Ok(())
}
