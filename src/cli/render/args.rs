//! The arguments of `embrace render`, and the samples and budget they ask for.

use std::path::PathBuf;

use clap::Args;

use crate::checkpoint::Target;
use crate::choice::Pick;
use crate::error::{Error, Result};
use crate::film::DisplayOptions;
use crate::integrator::Budget;
use crate::job::{EnvironmentOptions, ImageOptions, RenderOptions};
use crate::sampling::SamplerKind;

/// Arguments of `embrace render` (SPEC section 6).
#[derive(Args, Debug, Clone)]
pub struct RenderArgs {
    /// The scene (.gltf or .glb).
    pub scene: PathBuf,
    /// Output image, its format by its extension: .exr (OpenEXR, linear float), .png (8-bit sRGB
    /// through --exposure and --tonemap), .hdr (Radiance RGBE) or .pfm [default: SCENE-stem.exr
    /// in the current folder].
    #[arg(short = 'o', long = "output")]
    pub output: Option<PathBuf>,
    /// Also write an 8-bit sRGB PNG (the name must end in .png), through --exposure and --tonemap.
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Exposure and tone curve of the 8-bit outputs.
    #[command(flatten)]
    pub display: DisplayOptions,
    /// Size and camera.
    #[command(flatten)]
    pub image: ImageOptions,
    /// Samples per pixel [default: 64]; with --samples, the whole render's count (stratified and
    /// nrooks need it: their strata depend on it).
    #[arg(long, conflicts_with = "time")]
    pub spp: Option<u32>,
    /// Render progressively until this many seconds are spent instead of a fixed --spp.
    #[arg(long, value_name = "SECONDS", allow_hyphen_values = true)]
    pub time: Option<f64>,
    /// Render sample indices A ≤ i < B of every pixel (--spp N is --samples 0..N).
    #[arg(long, value_name = "A..B", conflicts_with = "time", value_parser = parse_samples)]
    pub samples: Option<(u32, u32)>,
    /// Write the exact per-pixel sums to this partial file, for `embrace merge` or --resume
    /// (the EXR is then written only when -o names it).
    #[arg(long, value_name = "FILE")]
    pub partial: Option<PathBuf>,
    /// Write the sums to this partial file every --checkpoint-every seconds, on SIGINT/SIGTERM
    /// and at the end [default with --resume: the resumed file].
    #[arg(long, value_name = "FILE")]
    pub checkpoint: Option<PathBuf>,
    /// Seconds between checkpoints.
    #[arg(long, value_name = "SECONDS", default_value_t = 60.0, allow_hyphen_values = true)]
    pub checkpoint_every: f64,
    /// Continue from this checkpoint (or partial file) of the same render; the image is the one
    /// an uninterrupted render gives. Under --time, the seconds it already spent count.
    #[arg(long, value_name = "FILE")]
    pub resume: Option<PathBuf>,
    /// The `--env*` flags.
    #[command(flatten)]
    pub environment: EnvironmentOptions,
    /// Strategy, sampler, depth, seed, threads and backend.
    #[command(flatten)]
    pub render: RenderOptions,
    /// Write the per-pixel variance of the mean: .exr, .hdr or .pfm linear, or .png greyscale
    /// (the mean of R, G and B, scaled to the largest; never tone-mapped).
    #[arg(long)]
    pub variance: Option<PathBuf>,
    /// Write the samples each pixel took: .exr, .hdr or .pfm (the count in every channel), or
    /// .png greyscale (linear, black 0 and white the most samples; never tone-mapped).
    #[arg(long, value_name = "FILE")]
    pub spp_map: Option<PathBuf>,
    /// Add AOV layers to the EXR: a comma list of albedo, normal, depth, position, variance, spp
    /// (never tone-mapped; kept exactly in partial files).
    #[arg(long, value_name = "LIST")]
    pub aov: Option<String>,
    /// Denoise the image with Intel Open Image Denoise (cargo feature `denoise`), guided by the
    /// first-hit albedo and normal; an EXR keeps the noisy image as layer noisy.R/G/B.
    #[arg(long)]
    pub denoise: bool,
    /// Write render statistics as JSON.
    #[arg(long)]
    pub stats: Option<PathBuf>,
    /// No progress bar or summary on stderr.
    #[arg(long, short = 'q')]
    pub quiet: bool,
}

/// `A..B` with A < B, as `--samples` takes it.
fn parse_samples(text: &str) -> std::result::Result<(u32, u32), String> {
    let need = || format!("need A..B, two sample indices with A < B (e.g. 0..64), not {text:?}");
    let (a, b) = text.split_once("..").ok_or_else(need)?;
    let (a, b) = (a.trim().parse::<u32>().map_err(|_| need())?, b.trim().parse::<u32>().map_err(|_| need())?);
    if a >= b {
        return Err(need());
    }
    Ok((a, b))
}

impl RenderArgs {
    /// The samples asked for, and the budget the job's settings are made for (the strata).
    pub(super) fn target(&self) -> Result<(Target, Budget)> {
        if let Some(t) = self.time {
            return Ok((Target::Seconds(t), Budget::new(1, Some(t))?));
        }
        if let (Some((a, b)), Some(t)) = (self.samples.filter(|s| s.0 > 0), self.render.noise_threshold) {
            return Err(Error::input(format!(
                "--samples {a}..{b} with --noise-threshold {t}: which pixels take samples {a}.. depends on the decisions made at samples 0..{a}, so an adaptive render cannot be split by sample ranges (render 0..{b}, or use --checkpoint and --resume)"
            )));
        }
        let Some((a, b)) = self.samples else {
            let n = self.spp.unwrap_or(64);
            return Ok((Target::Samples { start: 0, end: n }, Budget::new(n, None)?));
        };
        if self.render.method.strategy.is_auto() || self.render.method.sampler.is_auto() {
            return Err(Error::input(format!(
                "--samples {a}..{b} with --strategy/--sampler auto: the parts of one render must share one method, and auto chooses by measured time; name the method (an auto render's stats say which it chose)"
            )));
        }
        let stratified =
            matches!(self.render.method.sampler, Pick::Fixed(SamplerKind::Stratified | SamplerKind::NRooks));
        match self.spp {
            Some(n) if b > n => {
                Err(Error::input(format!("--samples {a}..{b} runs past --spp {n}, the render's total")))
            }
            Some(n) => Ok((Target::Samples { start: a, end: b }, Budget::new(n, None)?)),
            // The whole render needs no total: it is the range's end.
            None if stratified && a == 0 => Ok((Target::Samples { start: 0, end: b }, Budget::new(b, None)?)),
            None if stratified => Err(Error::input(format!(
                "--samples {a}..{b} with --sampler {}: name the render's total with --spp N (its strata depend on it; only 0..N is the whole render)",
                self.render.method.sampler
            ))),
            None => Ok((Target::Samples { start: a, end: b }, Budget::Spp(b))),
        }
    }

    /// Where checkpoints go: `--checkpoint`, else the `--resume` file (unless `--partial` names it).
    pub(super) fn checkpoint_file(&self) -> Option<PathBuf> {
        self.checkpoint.clone().or_else(|| self.resume.clone().filter(|r| Some(r) != self.partial.as_ref()))
    }
}
