//! `embrace merge`: partial renders of one scene and settings added up into one image.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use serde_json::json;

use crate::error::{Error, Result};
use crate::film::{self, DisplayOptions, Written};
use crate::partial::{self};

use super::outputs::{denoise_stats, image_metadata, path_json, ranges_json, warn_saturated, Denoised};
use super::progress::bytes_bar;

/// Arguments of `embrace merge` (SPEC section 6).
#[derive(Args, Debug, Clone)]
pub struct MergeArgs {
    /// Partial files of one render (same scene, map and settings; disjoint sample ranges).
    #[arg(required = true, value_name = "PART")]
    pub parts: Vec<PathBuf>,
    /// The merged image, its format by its extension: .exr (OpenEXR, linear float), .png (8-bit
    /// sRGB through --exposure and --tonemap), .hdr (Radiance RGBE) or .pfm.
    #[arg(short = 'o', long = "output", required_unless_present = "partial")]
    pub output: Option<PathBuf>,
    /// Also write an 8-bit sRGB PNG (the name must end in .png), through --exposure and --tonemap.
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Exposure and tone curve of the 8-bit outputs.
    #[command(flatten)]
    pub display: DisplayOptions,
    /// Write the per-pixel variance of the mean: .exr, .hdr or .pfm linear, or .png greyscale
    /// (the mean of R, G and B, scaled to the largest; never tone-mapped).
    #[arg(long)]
    pub variance: Option<PathBuf>,
    /// Write the merged sums as a partial file (to merge again, or to --resume).
    #[arg(long, value_name = "FILE")]
    pub partial: Option<PathBuf>,
    /// Denoise the merged image (cargo feature `denoise`), guided by the parts' albedo and normal
    /// sums (parts of a `render --denoise`); an EXR keeps the noisy image as layer noisy.R/G/B.
    #[arg(long)]
    pub denoise: bool,
    /// Write merge statistics as JSON.
    #[arg(long)]
    pub stats: Option<PathBuf>,
    /// No progress bar or summary on stderr.
    #[arg(long, short = 'q')]
    pub quiet: bool,
}

/// A merge in memory: what its files hold (those its flags name are written too).
pub struct MergeResult {
    /// The `--stats` JSON.
    pub stats: serde_json::Value,
    /// The merged partial (header and exact sums), as `--partial` writes it.
    pub partial: partial::Partial,
    /// The means and their variance (before denoising).
    pub film: film::Film,
    /// The image: the means, or the denoised means under `--denoise`.
    pub image: Vec<crate::Rgb>,
    /// The AOV layers the parts hold.
    pub aovs: crate::film::aov::Aovs,
}

/// `embrace merge`: the parts' sums added up, written as an image (and a partial file); with
/// neither `-o` nor `--partial` (a library caller's), only the result in memory.
pub fn merge(args: &MergeArgs) -> Result<MergeResult> {
    let t0 = Instant::now();
    if args.denoise {
        film::denoise::require()?;
    }
    let outputs =
        [args.output.as_ref(), args.png.as_ref(), args.variance.as_ref(), args.partial.as_ref(), args.stats.as_ref()];
    film::output::check_names(
        args.png.as_deref(),
        &[("-o", args.output.as_deref()), ("--variance", args.variance.as_deref())],
    )?;
    film::check_outputs(&outputs.into_iter().flatten().map(PathBuf::as_path).collect::<Vec<_>>())?;
    let bar = bytes_bar(args.quiet);
    let merged = partial::merge(&args.parts, &mut |done, total| {
        if let Some(b) = &bar {
            b.set_length(total);
            b.set_position(done);
        }
    })?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let (h, sums) = (&merged.partial.header, &merged.partial.sums);
    let spp = h.samples.count();
    let gaps = h.samples.gaps();
    if !gaps.0.is_empty() {
        eprintln!(
            "embrace: merge: the parts hold samples {} ({spp} spp); missing: {} — the image is the mean of the samples present",
            h.samples.describe(),
            gaps.describe()
        );
    }
    let film = sums.film();
    let in_memory = args.output.is_none() && args.partial.is_none();
    let denoised = match args.denoise && (args.output.is_some() || args.png.is_some() || in_memory) {
        true if !film::denoise::has_guides(sums) => {
            return Err(Error::file(
                &args.parts[0],
                "merge --denoise: the parts hold no albedo and normal sums for the denoiser's guides (render them with --denoise or --aov albedo,normal)",
            ))
        }
        true => Some(Denoised::of(sums, &film)?),
        false => None,
    };
    let image = denoised.as_ref().map_or(&film, |d| &d.film);
    let noisy = denoised.as_ref().map(|_| film.pixels.as_slice());
    let id = &h.identity;
    let embree = linked_embree(id.settings.get("backend").and_then(serde_json::Value::as_str));
    let metadata = image_metadata(id, embree, sums, h.seconds_render);
    let aovs = id.aovs().map_err(|e| Error::file(&args.parts[0], e))?;
    let mut written = Written::default();
    if let Some(o) = &args.output {
        written.add(o, super::outputs::write_output(o, image, sums, noisy, aovs, &args.display, &metadata))?;
    }
    if let Some(p) = &args.png {
        written.add(p, image.write_png(p, &args.display))?;
    }
    if let Some(p) = &args.variance {
        written.add(p, film.write_variance(p))?;
    }
    if let Some(p) = &args.partial {
        written.add(p, merged.partial.write(p))?;
    }
    let mut stats = json!({
        "command": "merge",
        "width": h.width,
        "height": h.height,
        "spp": spp,
        "samples": ranges_json(&h.samples),
        "gaps": ranges_json(&gaps),
        "parts": merged.parts.iter().map(|(p, r)| json!({
            "file": p.display().to_string(), "samples": ranges_json(r), "spp": r.count()
        })).collect::<Vec<_>>(),
        "sampler": h.sampler,
        "strategy": id.settings.get("strategy"),
        "seed": id.settings.get("seed"),
        "backend": id.settings.get("backend"),
        "settings": id.settings,
        "scene": id.scene,
        "environment": id.environment,
        "embrace": id.embrace,
        "seconds_total": t0.elapsed().as_secs_f64(),
        "seconds_render_parts": h.seconds_render,
        "rays_traced": h.rays.total(),
        "rays_camera": h.rays.camera,
        "rays_bounce": h.rays.bounce,
        "rays_shadow": h.rays.shadow,
        "invalid_samples": h.invalid_samples,
        "saturated_samples": h.saturated_samples,
        "output": path_json(args.output.as_deref()),
        "partial": path_json(args.partial.as_deref()),
    });
    denoise_stats(&mut stats, denoised.as_ref().map(|d| d.seconds));
    if let Some(p) = &args.stats {
        written.add(p, film::write_json(p, &stats))?;
    }
    written.keep();
    warn_saturated(h.saturated_samples);
    if !args.quiet {
        let to: Vec<String> =
            [&args.output, &args.partial].into_iter().flatten().map(|p| p.display().to_string()).collect();
        eprintln!(
            "embrace: merged {} part(s): {}×{}, samples {} ({spp} spp) in {:.2} s → {}",
            merged.parts.len(),
            h.width,
            h.height,
            h.samples.describe(),
            t0.elapsed().as_secs_f64(),
            to.join(", ")
        );
    }
    let image = image.pixels.clone();
    Ok(MergeResult { stats, partial: merged.partial, film, image, aovs })
}

/// The Embree version this binary links when the parts were traced by Embree ("none" in the
/// header otherwise): a partial file does not record its renderer's, so this is the best guess
/// the merge can make (exact when the parts were rendered with this build).
fn linked_embree(backend: Option<&str>) -> Option<String> {
    #[cfg(feature = "embree")]
    if backend == Some("embree") {
        return crate::accel::embree::version();
    }
    let _ = backend;
    None
}
