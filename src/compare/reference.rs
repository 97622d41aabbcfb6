//! The reference a comparison measures against: read from `--reference`, or rendered with
//! [`REFERENCE`] and cached in the output folder under a key of everything that shapes it.

use std::fmt::Write as _;
use std::path::Path;

use super::method::{settings_for, Method};
use super::CompareArgs;
use crate::accel;
use crate::choice::Pick;
use crate::error::{Error, Result};
use crate::film::{self, Film};
use crate::integrator::{Budget, Settings, Strategy};
use crate::job::RenderJob;
use crate::sampling::SamplerKind;
use crate::Rgb;

/// Samples per pixel of a rendered reference when `--reference-spp` is not given.
pub const DEFAULT_REFERENCE_SPP: u32 = 4096;

/// Seed of the rendered reference: far from the seeds 0..K of the measured renders, so that the
/// reference's own noise is independent of theirs and does not hide their error.
pub const REFERENCE_SEED: u64 = 0x7265_6665_7265_6e63;

/// The method a rendered reference uses.
pub const REFERENCE: Method = Method {
    strategy: Pick::Fixed(Strategy::Mis),
    compensate: true,
    light_samples: 1,
    sampler: Pick::Fixed(SamplerKind::Sobol),
    backend: None,
    adaptive: false,
    denoise: false,
};

/// Reads `--reference`: an OpenEXR of exactly the comparison's size with finite pixels.
pub(super) fn read_reference(path: &Path, width: u32, height: u32) -> Result<Film> {
    let (w, h, pixels) = film::read_exr(path)?;
    if (w, h) != (width, height) {
        return Err(Error::file(path, format!("reference is {w}×{h}, but the comparison renders {width}×{height}")));
    }
    if pixels.iter().any(|p| !p.is_finite()) {
        return Err(Error::file(path, "reference has non-finite pixels"));
    }
    let n = pixels.len();
    Ok(Film { width: w, height: h, pixels, variance: vec![Rgb::ZERO; n] })
}

/// 64-bit FNV-1a, for cache keys that must be stable across runs and Rust versions.
fn fnv1a(state: u64, bytes: &[u8]) -> u64 {
    bytes.iter().fold(state, |h, &b| (h ^ b as u64).wrapping_mul(0x0100_0000_01b3))
}

/// The rendered reference ([`REFERENCE`], `spp`, [`REFERENCE_SEED`]), read from the cache in the
/// output folder when an earlier run made it for the same scene file contents, size, camera,
/// depth, environment flags and map contents, `--light-scale` and a black default sky, and spp; rendered and cached otherwise.
pub(super) fn cached_reference(job: &RenderJob, args: &CompareArgs, spp: u32) -> Result<Film> {
    let flags = &args.environment;
    let read = |p: &Path| std::fs::read(p).map_err(|e| Error::file(p, format!("cannot read: {e}")));
    let mut description = String::new();
    let _ = writeln!(description, "embrace compare reference v1");
    let _ = writeln!(description, "scene {}", args.scene.display());
    let _ = writeln!(
        description,
        "size {}x{} camera {:?} max_depth {}",
        args.image.width, args.image.height, args.image.camera, args.trace.max_depth
    );
    let _ = writeln!(
        description,
        "env {:?} mapping {:?} scale {:?} rotate {:?} sanitize {} filter {}",
        job.environment_file.as_ref().map(|p| p.display().to_string()),
        flags.mapping.map(|m| m.name()),
        flags.scale,
        flags.rotate,
        flags.sanitize,
        flags.filter
    );
    // Only where they apply, so that the keys of other references stay as they were.
    if job.light_scale != 1.0 && !job.scene.lights.is_empty() {
        let _ = writeln!(description, "light_scale {}", job.light_scale);
    }
    if job.black_default {
        let _ = writeln!(description, "environment black (a scene with lights and no map)");
    }
    let _ = writeln!(description, "method {REFERENCE} seed {REFERENCE_SEED} spp {spp}");
    let mut key = fnv1a(0xcbf2_9ce4_8422_2325, description.as_bytes());
    key = fnv1a(key, &read(&args.scene)?);
    if let Some(p) = &job.environment_file {
        key = fnv1a(key, &read(p)?);
    }
    let path = args.out.join(format!("reference-{key:016x}.exr"));
    if path.exists() {
        // A damaged or foreign cache file is rendered again rather than trusted.
        if let Ok(film) = read_reference(&path, args.image.width, args.image.height) {
            if !args.quiet {
                eprintln!("compare: reusing the cached reference {}", path.display());
            }
            return Ok(film);
        }
    }
    let acc = accel::build(&job.scene, REFERENCE.backend.unwrap_or_default())?;
    let budget = Budget::Spp(spp);
    let settings = Settings { seed: REFERENCE_SEED, ..settings_for(job, &REFERENCE, budget, 0, None) };
    let r = job.integrator(acc.as_ref(), settings)?.run(budget, &|_| {})?.rendered;
    if !args.quiet {
        eprintln!("compare: rendered the reference ({spp} spp {REFERENCE}) in {:.2} s → {}", r.seconds, path.display());
    }
    r.film.write_exr(&path)?;
    film::write_bytes(&path.with_extension("txt"), description.as_bytes())?;
    Ok(r.film)
}
