//! Progress bars on a terminal: a render's samples (or its time budget) and a merge's bytes.

use std::io::IsTerminal;

use crate::checkpoint::Target;
use crate::integrator::Progress;

pub(super) fn progress_bar(quiet: bool, target: Target) -> Option<indicatif::ProgressBar> {
    if quiet || !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(1);
    let template = match target {
        Target::Seconds(_) => "{spinner} rendering [{bar:40}] {msg}, {elapsed} of the time budget",
        Target::Samples { .. } => "{spinner} rendering [{bar:40}] {msg}",
    };
    if let Ok(style) = indicatif::ProgressStyle::with_template(template) {
        bar.set_style(style.progress_chars("=> "));
    }
    Some(bar)
}

pub(super) fn show_progress(bar: Option<&indicatif::ProgressBar>, target: Target, p: Progress) {
    let Some(b) = bar else { return };
    match (p, target) {
        (Progress::Tiles { done, total, spp }, Target::Samples { end, .. }) => {
            b.set_length(total.max(1));
            b.set_position(done);
            // indicatif's own ETA follows the rate of recent steps, which the first block
            // (warm-up, one sample) misjudges: the mean rate since the start is steadier.
            let elapsed = b.elapsed().as_secs_f64();
            // The first tiles also pay for the threads' warm-up: no estimate from them alone.
            let eta = match elapsed >= 0.3 && done * 50 >= total {
                false => "ETA …".to_string(),
                true => format!("ETA {}", seconds(elapsed * (total.saturating_sub(done)) as f64 / done as f64)),
            };
            b.set_message(format!("{spp}/{end} spp, {} elapsed, {eta}", seconds(elapsed)));
        }
        (Progress::Pass { spp, elapsed }, Target::Seconds(limit)) => {
            b.set_length((limit * 1000.0) as u64);
            b.set_position(((elapsed * 1000.0) as u64).min((limit * 1000.0) as u64));
            b.set_message(format!("{spp} spp"));
        }
        _ => {}
    }
}

/// Seconds as a progress display shows them: "0.4 s", "12 s", "3 min 05 s".
fn seconds(t: f64) -> String {
    match t {
        t if t < 10.0 => format!("{t:.1} s"),
        t if t < 60.0 => format!("{t:.0} s"),
        t => format!("{} min {:02} s", (t / 60.0) as u64, (t % 60.0) as u64),
    }
}

/// A bar over the bytes of the parts a merge reads.
pub(super) fn bytes_bar(quiet: bool) -> Option<indicatif::ProgressBar> {
    if quiet || !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(1);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{spinner} merging [{bar:40}] {bytes}/{total_bytes}, ETA {eta}")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    Some(bar)
}
