//! The library's entry points for a host language (the Python module): each command's arguments
//! parsed from the command line's own flags by the command line's own parser, run as the command
//! line runs them, the results kept in memory. Nothing here renders, merges or measures itself,
//! so a host's results are the command line's bits.

use std::path::{Path, PathBuf};

use clap::Parser;
use glam::{Vec2, Vec3};

use crate::bsdf::Phong;
use crate::cli::{Host, MergeArgs, MergeResult, RenderArgs, RenderResult};
use crate::compare::CompareArgs;
use crate::env::{Environment, Filter, Mapping};
use crate::error::{Error, Result};
use crate::partial::Partial;
use crate::stop::StopRequest;
use crate::Rgb;

/// `embrace render`'s flags, parsed as the command line parses them.
#[derive(Parser, Debug)]
#[command(name = "embrace render", no_binary_name = true)]
struct RenderCommand {
    #[command(flatten)]
    args: RenderArgs,
}

/// `embrace compare`'s flags, parsed as the command line parses them.
#[derive(Parser, Debug)]
#[command(name = "embrace compare", no_binary_name = true)]
struct CompareCommand {
    #[command(flatten)]
    args: CompareArgs,
}

/// A parse error as the input error of the command line's one line (its exit 2).
fn usage(e: clap::Error) -> Error {
    Error::input(crate::cli::usage_line(&e))
}

/// `embrace render ARGV…`'s arguments (the scene first, as on the command line).
pub fn parse_render(argv: &[String]) -> Result<RenderArgs> {
    RenderCommand::try_parse_from(argv).map(|c| c.args).map_err(usage)
}

/// `embrace compare ARGV…`'s arguments.
pub fn parse_compare(argv: &[String]) -> Result<CompareArgs> {
    CompareCommand::try_parse_from(argv).map(|c| c.args).map_err(usage)
}

/// `embrace render` of `args`, its results in memory (files only where its flags name them);
/// `stop` is polled between blocks, a true answer stopping the render as a SIGINT would.
pub fn render(args: &RenderArgs, stop: impl Fn() -> bool + Send + Sync + 'static) -> Result<RenderResult> {
    crate::cli::render_hosted(args, Host::in_memory(StopRequest::polling(stop)))
}

/// `embrace merge PARTS… [--denoise] [--quiet]`, the result in memory only.
pub fn merge(parts: Vec<PathBuf>, denoise: bool, quiet: bool) -> Result<MergeResult> {
    let args = MergeArgs {
        parts,
        output: None,
        png: None,
        display: Default::default(),
        variance: None,
        partial: None,
        denoise,
        stats: None,
        quiet,
    };
    crate::cli::merge(&args)
}

/// `embrace compare` of `args`: `results.csv`'s text (one row per method × budget × seed),
/// and with `write` every file the command line writes into `--out`.
pub fn compare(args: &CompareArgs, write: bool) -> Result<String> {
    let outcome = crate::compare::outcome(args)?;
    if write {
        crate::compare::write_outcome(&outcome, args)?;
    }
    Ok(crate::compare::results_csv(&outcome))
}

/// `info --json` of a scene.
pub fn scene_info(path: &Path) -> Result<serde_json::Value> {
    crate::cli::scene_info(path)
}

/// A partial file read (checked as `merge` checks it).
pub fn read_partial(path: &Path) -> Result<Partial> {
    Partial::read(path)
}

/// Directions drawn by the Phong BRDF's sampler in its local frame (normal +z) from uniforms
/// `u` = (component, u1, u2), and their pdf per steradian; a zero-weight draw (a lobe direction
/// below the surface, wo.z ≤ 0, a black BRDF) is direction 0 with pdf 0.
pub fn phong_samples(wo: Vec3, exponent: f32, rho_d: Rgb, rho_s: Rgb, u: &[[f32; 3]]) -> Vec<(Vec3, f32)> {
    let phong = Phong::new(rho_d, rho_s, exponent);
    u.iter()
        .map(|u| phong.sample(wo, u[0], Vec2::new(u[1], u[2])).map_or((Vec3::ZERO, 0.0), |s| (s.wi, s.pdf)))
        .collect()
}

/// An environment map read as `--env FILE --env-mapping MAPPING --env-filter FILTER` reads it
/// (names as the flags take them; none: the flags' defaults).
pub fn load_environment(path: &Path, mapping: Option<&str>, filter: Option<&str>) -> Result<Environment> {
    use clap::ValueEnum;
    fn named<T: ValueEnum + Default>(flag: &str, name: Option<&str>) -> Result<T> {
        let Some(name) = name else { return Ok(T::default()) };
        T::from_str(name, true).map_err(|_| {
            let names: Vec<String> = T::value_variants()
                .iter()
                .filter_map(|v| v.to_possible_value())
                .map(|v| v.get_name().to_string())
                .collect();
            Error::input(format!("{flag} {name}: not one of {}", names.join(", ")))
        })
    }
    let mapping: Mapping = named("--env-mapping", mapping)?;
    let filter: Filter = named("--env-filter", filter)?;
    Environment::load_filtered(path, mapping, 1.0, 0.0, false, filter).map(|(env, _)| env)
}

/// Directions drawn by the map's importance sampling (world frame) from uniforms `u` in [0,1)²,
/// and their pdf per steradian; a zero-weight draw is direction 0 with pdf 0.
pub fn environment_samples(env: &Environment, u: &[[f32; 2]]) -> Vec<(Vec3, f32)> {
    u.iter().map(|u| env.sample(Vec2::new(u[0], u[1])).map_or((Vec3::ZERO, 0.0), |s| (s.dir, s.pdf))).collect()
}
