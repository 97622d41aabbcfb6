//! What `embrace render` and `embrace merge` both write: the image (an EXR with its layers and
//! header attributes, or another format), the spp map, the denoised image, and the `--stats`
//! parts they share.

use std::path::Path;
use std::time::Instant;

use serde_json::json;

use crate::error::{Error, Result};
use crate::film::aov::Aovs;
use crate::film::{self, DisplayOptions, Metadata};
use crate::partial::{Identity, Ranges};

use super::command_line;

/// `--aov`'s layers live in an EXR: refuses them with an `-o` of another format.
pub(super) fn check_aov_output(aovs: Aovs, output: Option<&Path>) -> Result<()> {
    match output {
        Some(o) if !aovs.is_empty() && film::Format::of(o) != Some(film::Format::Exr) => Err(Error::input(format!(
            "--aov: the layers go into an OpenEXR image, and -o {} is not one (name it .exr)",
            o.display()
        ))),
        _ => Ok(()),
    }
}

/// A denoised image and the seconds the denoiser took.
pub(super) struct Denoised {
    /// The denoised means (the variance stays the noisy mean's).
    pub film: film::Film,
    /// Seconds spent denoising (the guides' means included).
    pub seconds: f64,
}

impl Denoised {
    /// `film` denoised with the albedo and normal guides of `sums`.
    pub fn of(sums: &film::Sums, film: &film::Film) -> Result<Denoised> {
        let t = Instant::now();
        let film = film::denoise::denoise_film(sums, film)?;
        Ok(Denoised { film, seconds: t.elapsed().as_secs_f64() })
    }
}

/// The `--stats` keys of denoising: whether it ran, the OIDN version and its seconds.
pub(super) fn denoise_stats(stats: &mut serde_json::Value, seconds: Option<f64>) {
    stats["denoised"] = json!(seconds.is_some());
    stats["oidn_version"] = json!(seconds.and(film::denoise::version()));
    stats["seconds_denoise"] = json!(seconds);
}

/// Writes the image: an EXR with the alpha channel, the noisy image (when `film` is denoised)
/// and the `aovs` layers, another format as [`film::Film::write_image`] does.
pub(super) fn write_output(
    path: &Path,
    film: &film::Film,
    sums: &film::Sums,
    noisy: Option<&[crate::Rgb]>,
    aovs: Aovs,
    display: &DisplayOptions,
    metadata: &Metadata,
) -> Result<()> {
    match film::Format::of(path) {
        Some(film::Format::Exr) => film::aov::write_exr(path, sums, film, noisy, aovs, metadata),
        _ => film.write_image(path, display),
    }
}

/// The samples of each pixel as a data map (the count in R, G and B; greyscale when PNG).
pub fn write_spp_map(path: &Path, sums: &crate::film::Sums) -> Result<()> {
    let counts: Vec<crate::Rgb> = sums.pixels.iter().map(|p| crate::Rgb::splat(p.count as f32)).collect();
    film::output::write_data_map(path, sums.width, sums.height, &counts)
}

/// Warns on stderr of the `n` samples that saturated the exact sums, if any.
pub(super) fn warn_saturated(n: u64) {
    if n > 0 {
        eprintln!(
            "embrace: warning: {n} sample(s) saturated the exact sums (a radiance past about 1e13, or a pixel's total past 9.2e18); those pixels are clamped"
        );
    }
}

/// The `embrace.*` header attributes of an image of `sums` rendered as `id` says (SPEC section 8):
/// spp is the most samples of a pixel (with the mean under --noise-threshold), seconds those
/// spent rendering the samples (every session's, every part's).
pub(super) fn image_metadata(id: &Identity, embree: Option<String>, sums: &film::Sums, seconds: f64) -> Metadata {
    let setting = |k: &str| match id.settings.get(k) {
        Some(serde_json::Value::String(s)) => s.clone(),
        Some(v) => v.to_string(),
        None => String::new(),
    };
    let (environment, environment_hash) = match &id.environment {
        Some(e) => (e.file.clone(), e.blake3.clone()),
        None => {
            let s = id.settings.get("uniform_env_radiance").and_then(serde_json::Value::as_f64).unwrap_or(1.0);
            // 0: the black default of a scene with lights, or --uniform-env --env-scale 0.
            let what = if s == 0.0 {
                "none (black)".to_string()
            } else {
                format!("none (uniform sky of radiance {})", s as f32)
            };
            (what, String::new())
        }
    };
    let metadata = Metadata::default()
        .text("version", &id.embrace)
        .text("command", command_line())
        .text("scene", &id.scene.file)
        .text("scene_blake3", &id.scene.blake3)
        .text("environment", environment)
        .text("environment_blake3", environment_hash)
        .text("backend", setting("backend"))
        .text("embree_version", embree.unwrap_or_else(|| "none".into()))
        .text("sampler", setting("sampler"))
        .text("strategy", setting("strategy"))
        .text("seed", setting("seed"))
        .float("spp", f64::from(sums.max_count()))
        .float("seconds", seconds);
    if !id.settings.contains_key("noise_threshold") {
        return metadata;
    }
    let n = sums.pixels.len().max(1) as f64;
    metadata.float("mean_spp", sums.pixels.iter().map(|p| f64::from(p.count)).sum::<f64>() / n)
}

/// Sample ranges as the `--stats` JSON has them: a list of [A, B] pairs.
pub(super) fn ranges_json(r: &Ranges) -> serde_json::Value {
    json!(r.0.iter().map(|&(a, b)| [a, b]).collect::<Vec<_>>())
}

/// A file as the `--stats` JSON names it: its path, or null when none.
pub(super) fn path_json(p: Option<&Path>) -> serde_json::Value {
    json!(p.map(|p| p.display().to_string()))
}
