//! A render that survives its process: it may start from a checkpoint (`--resume`), writes its
//! exact sums to a checkpoint every so often (`--checkpoint`, `--checkpoint-every`), and stops
//! cleanly between blocks when asked to (SIGINT, SIGTERM: [`crate::stop`]).
//!
//! Resuming continues the sample indices where the checkpoint ends, into the same exact sums, so
//! the final image is byte-identical to an uninterrupted render with the same arguments. The
//! checkpoint must be of the same render (scene, map, settings: [`Identity`]) and hold one range
//! that starts where the requested one does. Under `--time T` the budget counts the render
//! seconds already spent, which the checkpoint records: a one-hour render stopped after 50
//! minutes renders 10 more when resumed (and nothing more when T is already spent).

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::error::{Error, Result};
use crate::film::{SQ_BITS, SUM_BITS};
use crate::integrator::{Accumulated, BlockEnd, Flow, Integrator, Progress, Work};
use crate::partial::{check_same_render, Header, Identity, Partial, Ranges, Rays};
use crate::stop::StopRequest;

/// What a render adds: a sample range, or a time budget from sample 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Target {
    /// Sample indices `start..end` (`--spp N` is `0..N`).
    Samples {
        /// The first index.
        start: u32,
        /// One past the last.
        end: u32,
    },
    /// Progressive passes from sample 0 until this many render seconds are spent in all.
    Seconds(f64),
}

/// Where a render comes from and where its checkpoints go.
pub struct Plan<'a> {
    /// The samples wanted.
    pub target: Target,
    /// The render's identity (needed to resume and to checkpoint).
    pub identity: Option<&'a Identity>,
    /// `--resume FILE`.
    pub resume: Option<&'a Path>,
    /// `--checkpoint FILE` and its interval in seconds.
    pub checkpoint: Option<(&'a Path, f64)>,
    /// Asked to stop by a signal.
    pub stop: &'a StopRequest,
    /// Called once the render is sure to start (a checkpoint to resume from has been accepted),
    /// so that what it prints never precedes the one line of a refusal.
    pub on_start: &'a dyn Fn(),
}

/// What a resumed render started from.
#[derive(Clone, Debug)]
pub struct Resumed {
    /// The checkpoint.
    pub file: PathBuf,
    /// Its samples.
    pub samples: Ranges,
    /// Render seconds it had spent.
    pub seconds_render: f64,
}

/// A finished (or stopped) render.
pub struct Outcome {
    /// The sums of all samples (the checkpoint's included) and this run's rays and time.
    pub done: Accumulated,
    /// The sample indices in the sums.
    pub samples: Ranges,
    /// The checkpoint it resumed from.
    pub resumed: Option<Resumed>,
    /// Checkpoints written (the last one included).
    pub checkpoints: u32,
    /// The signal that stopped it early.
    pub signal: Option<i32>,
    /// Render seconds of every session that made these sums.
    pub seconds_total: f64,
    /// Rays of every session.
    pub rays_total: Rays,
    /// Non-finite samples of every session.
    pub invalid_total: u64,
}

impl Outcome {
    /// The partial file of these sums.
    pub fn partial(&self, identity: &Identity, integrator: &Integrator, written_by: &str) -> Partial {
        let header = header(identity, integrator, self.samples.clone(), &self.done, written_by);
        Partial {
            header: Header {
                rays: self.rays_total,
                invalid_samples: self.invalid_total,
                seconds_render: self.seconds_total,
                ..header
            },
            sums: self.done.sums.clone(),
        }
    }
}

fn header(identity: &Identity, integrator: &Integrator, samples: Ranges, a: &Accumulated, by: &str) -> Header {
    let s = integrator.settings();
    Header {
        identity: identity.clone(),
        width: s.width,
        height: s.height,
        sampler: s.sampler.name(),
        samples,
        sum_bits: SUM_BITS,
        sq_bits: SQ_BITS,
        saturated_samples: a.sums.saturated,
        invalid_samples: a.invalid_samples,
        rays: a.rays.into(),
        seconds_render: a.seconds,
        written_by: by.into(),
        aov_sums: !a.sums.aov.is_empty(),
    }
}

/// The checkpoint `path` as a start for `target`: its partial and the index it ends at.
fn resume_from(path: &Path, identity: &Identity, target: Target, adaptive: bool) -> Result<(Partial, u32)> {
    let part = Partial::read(path)?;
    let p = path.display().to_string();
    check_same_render(identity, "this render", &part.header.identity, &p, "cannot resume from it")?;
    let start = match target {
        Target::Samples { start, .. } => start,
        Target::Seconds(_) => 0,
    };
    let next = match part.header.samples.0.as_slice() {
        [] => start,
        [(a, b)] if *a == start => *b,
        _ => {
            return Err(Error::file(
                path,
                format!(
                    "cannot resume: it holds samples {}, not one range from sample {start}",
                    part.header.samples.describe()
                ),
            ))
        }
    };
    if let Target::Samples { end, .. } = target {
        if next > end {
            return Err(Error::file(
                path,
                format!("cannot resume: it already holds samples {start}..{next}, past the {start}..{end} asked for"),
            ));
        }
    }
    // An adaptive render's pixels hold prefixes of its range, the longest all of it.
    let consistent = match adaptive {
        false => part.sums.uniform_count() == Some(next - start),
        true => part.sums.max_count() == next - start,
    };
    if !consistent {
        return Err(Error::file(path, "cannot resume: its pixels do not all hold the same samples"));
    }
    Ok((part, next))
}

/// Renders `plan` with `integrator`; `progress` is called as the tiles and passes finish.
pub fn run(integrator: &Integrator, plan: &Plan, progress: &(dyn Fn(Progress) + Sync)) -> Result<Outcome> {
    let start = match plan.target {
        Target::Samples { start, .. } => start,
        Target::Seconds(_) => 0,
    };
    let (resumed, start_sums, next) = match (plan.resume, plan.identity) {
        (Some(path), Some(id)) => {
            let (part, next) = resume_from(path, id, plan.target, integrator.settings().adaptive.is_some())?;
            let r = Resumed {
                file: path.to_path_buf(),
                samples: part.header.samples.clone(),
                seconds_render: part.header.seconds_render,
            };
            (Some((r, part.header)), Some(part.sums), next)
        }
        (Some(_), None) => return Err(Error::internal("resuming needs the render's identity")),
        (None, _) => (None, None, start),
    };
    (plan.on_start)();
    let prior_seconds = resumed.as_ref().map_or(0.0, |(_, h)| h.seconds_render);
    let work = match plan.target {
        Target::Samples { end, .. } => Work::Samples { first: next, end },
        // Nothing is left of the budget: the checkpoint's samples are the image.
        Target::Seconds(t) if resumed.is_some() && t <= prior_seconds => Work::Samples { first: next, end: next },
        Target::Seconds(t) => Work::Seconds { first: next, seconds: t - prior_seconds },
    };
    let prior = resumed.as_ref().map(|(_, h)| h);
    let totals = |a: &Accumulated| {
        (
            prior.map_or(Rays::default(), |h| h.rays).plus(a.rays.into()),
            prior.map_or(0, |h| h.invalid_samples) + a.invalid_samples,
            prior_seconds + a.seconds,
        )
    };
    let checkpoint_header = |a: &Accumulated| -> Option<Header> {
        let id = plan.identity?;
        let (rays, invalid, seconds) = totals(a);
        let h = header(id, integrator, Ranges::one(start, a.next), a, "checkpoint");
        Some(Header { rays, invalid_samples: invalid, seconds_render: seconds, ..h })
    };

    let mut written = 0u32;
    let mut written_at = None;
    let mut failed = None;
    let mut last = Instant::now();
    let mut after_block = |at: &BlockEnd| -> Flow {
        let signal = plan.stop.signal();
        if let Some((path, every)) = plan.checkpoint {
            if signal.is_some() || last.elapsed().as_secs_f64() >= every {
                let a = at.accumulated();
                if let Some(h) = checkpoint_header(&a) {
                    match crate::partial::format::write(path, &h, &a.sums) {
                        Ok(()) => {
                            written += 1;
                            written_at = Some(a.next);
                        }
                        Err(e) => {
                            failed = Some(e);
                            return Flow::Stop;
                        }
                    }
                }
                last = Instant::now();
            }
        }
        if signal.is_some() {
            Flow::Stop
        } else {
            Flow::Continue
        }
    };
    let done = integrator.run_from(work, start_sums.as_ref(), progress, &mut after_block)?;
    if let Some(e) = failed {
        return Err(e);
    }
    // The last state goes to the checkpoint too, so that it can be extended later.
    if let (Some((path, _)), Some(h)) = (plan.checkpoint, checkpoint_header(&done)) {
        if written_at != Some(done.next) {
            crate::partial::format::write(path, &h, &done.sums)?;
            written += 1;
        }
    }
    let (rays_total, invalid_total, seconds_total) = totals(&done);
    Ok(Outcome {
        samples: Ranges::one(start, done.next),
        resumed: resumed.map(|(r, _)| r),
        checkpoints: written,
        signal: if done.stopped { plan.stop.signal() } else { None },
        seconds_total,
        rays_total,
        invalid_total,
        done,
    })
}
