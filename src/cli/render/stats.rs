//! A finished render's `--stats` JSON and the summary line it prints on stderr.

use std::fmt::Write as _;
use std::path::Path;

use serde_json::json;

use crate::checkpoint::Outcome;
use crate::cli::command_line;
use crate::cli::outputs::{denoise_stats, path_json, ranges_json};
use crate::integrator::{AdaptiveSummary, Rendered, Strategy};
use crate::job::RenderJob;
use crate::stop;

/// A finished render, for its statistics and summary line.
pub(super) struct Run<'a> {
    pub(super) job: &'a RenderJob,
    pub(super) accel: &'a dyn crate::accel::Accel,
    pub(super) rendered: &'a Rendered,
    pub(super) outcome: &'a Outcome,
    /// The EXR and the partial file written, where they are.
    pub(super) outputs: [Option<&'a Path>; 2],
    pub(super) checkpoint: Option<&'a Path>,
    pub(super) spp_map: Option<&'a Path>,
    /// The PNG and the variance map, where written (for the summary line).
    pub(super) images: [Option<&'a Path>; 2],
    /// The settings rendered with (after an automatic choice).
    pub(super) settings: &'a crate::integrator::Settings,
    /// The pilots' choice, under `auto`.
    pub(super) auto: Option<&'a crate::auto::Choice>,
    pub(super) seconds_build: f64,
    /// Seconds spent denoising, when the image was denoised.
    pub(super) seconds_denoise: Option<f64>,
}

impl Run<'_> {
    fn spp(&self) -> u32 {
        self.outcome.done.sums.max_count()
    }

    fn adaptive(&self) -> Option<AdaptiveSummary> {
        self.settings.adaptive.map(|a| a.summary(&self.outcome.done.sums))
    }

    /// The `--stats` JSON (SPEC section 6's keys and more).
    pub(super) fn stats(&self, seconds_total: f64) -> serde_json::Value {
        let (job, r, s, o) = (self.job, self.rendered, self.settings, self.outcome);
        let rays = r.rays.total();
        let strategy_used = if r.fell_back { Strategy::Bsdf } else { s.strategy };
        let adaptive = self.adaptive().map(|a| {
            json!({
                "threshold": a.threshold,
                "mean_spp": a.mean_spp,
                "min_spp": a.min_spp,
                "max_spp": a.max_spp,
                "pixels_converged": a.pixels_converged,
                "pixels": a.pixels,
                "near_black_floor": a.floor,
                "min_spp_before_stopping": crate::integrator::adaptive::MIN_SPP,
            })
        });
        let mut stats = json!({
            "backend": self.accel.name(),
            "embree_version": self.accel.version(),
            "width": s.width,
            "height": s.height,
            "spp": self.spp(),
            "samples": ranges_json(&o.samples),
            "time_budget": job.budget.seconds(),
            "strategy": s.strategy.name(),
            "strategy_used": strategy_used.name(),
            "mis": s.heuristic.name(),
            "mis_compensation": s.compensate,
            "sampler": s.sampler.name(),
            "scramble": s.scramble,
            "max_depth": s.max_depth,
            "seed": s.seed,
            "seconds_total": seconds_total,
            "seconds_build": self.seconds_build,
            "seconds_render": r.seconds,
            "seconds_render_all_sessions": o.seconds_total,
            "rays_traced": rays,
            "rays_camera": r.rays.camera,
            "rays_bounce": r.rays.bounce,
            "rays_shadow": r.rays.shadow,
            "rays_per_second": rays as f64 / r.seconds.max(1e-9),
            "triangles": job.scene.triangle_count(),
            "threads": s.threads,
            "scene_bytes": job.scene.memory_bytes(),
            "accel_bytes": self.accel.memory_bytes(),
            "env": job.environment_file.as_ref().map(|p| p.display().to_string()),
            "env_texels_zeroed": job.texels_zeroed,
            "invalid_samples": r.invalid_samples,
            "saturated_samples": o.done.sums.saturated,
            "output": path_json(self.outputs[0]),
            "partial": path_json(self.outputs[1]),
            "checkpoint": path_json(self.checkpoint),
            "checkpoints_written": o.checkpoints,
            "resumed_from": o.resumed.as_ref().map(|r| json!({
                "file": r.file.display().to_string(),
                "samples": ranges_json(&r.samples),
                "seconds_render": r.seconds_render,
            })),
            "interrupted_by": o.signal.map(stop::name),
            "spp_map": path_json(self.spp_map),
            "adaptive": adaptive,
            "auto": self.auto.map(|c| c.json(job.budget.seconds())),
        });
        // Set apart: one more key in the literal above passes json!'s recursion limit.
        stats["env_filter"] = json!(job.map.as_ref().map(|m| m.filter.name()));
        stats["light_samples"] = json!(s.light_samples);
        stats["scene"] = json!(job.scene.path.display().to_string());
        stats["command"] = json!(command_line());
        stats["version"] = json!(env!("CARGO_PKG_VERSION"));
        denoise_stats(&mut stats, self.seconds_denoise);
        stats
    }

    /// The line on stderr after a render.
    pub(super) fn summary(&self) -> String {
        let (r, s, o) = (self.rendered, self.settings, self.outcome);
        let mut notes = String::new();
        if o.samples.0.first().is_some_and(|&(a, _)| a > 0) {
            let _ = write!(notes, " (samples {})", o.samples.describe());
        }
        if let Some(t) = self.job.budget.seconds() {
            let _ = write!(notes, " (reached within --time {t})");
        }
        if let Some(c) = self.auto {
            let _ = write!(notes, " (auto: {})", c.method());
        }
        if let Some(a) = self.adaptive() {
            let _ = write!(
                notes,
                " (adaptive to {}: mean {:.1} spp, {} of {} pixels converged)",
                a.threshold, a.mean_spp, a.pixels_converged, a.pixels
            );
        }
        if self.seconds_denoise.is_some() {
            notes.push_str(" (denoised)");
        }
        if let Some(res) = &o.resumed {
            let _ = write!(notes, " (resumed from {} at {} spp)", res.file.display(), res.samples.count());
        }
        let stopped = o.signal.map(|sig| format!("stopped by {}: ", stop::name(sig))).unwrap_or_default();
        let written = self.outputs.iter().chain(&self.images).chain(std::iter::once(&self.spp_map));
        let mut to: Vec<String> = written.flatten().map(|p| p.display().to_string()).collect();
        if let Some(c) = self.checkpoint {
            to.push(format!("checkpoint {}", c.display()));
        }
        format!(
            "embrace: {stopped}{}×{} at {} spp{notes} in {:.2} s ({:.2} Mrays/s, {}, {} thread(s)) → {}",
            s.width,
            s.height,
            self.spp(),
            r.seconds,
            r.rays.total() as f64 / r.seconds.max(1e-9) / 1e6,
            self.accel.name(),
            s.threads,
            to.join(", ")
        )
    }
}
