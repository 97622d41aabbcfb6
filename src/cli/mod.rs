//! The command line of SPEC section 6: the subcommands' arguments (flag groups shared through
//! [`crate::job`]) and the mapping of errors to exit codes (2 bad input, 1 internal, never a
//! panic's 101). Each subcommand lives in a file of its own.

mod info;
mod merge;
mod outputs;
mod progress;
mod render;

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

use crate::error::{Error, Result};
use crate::job::{EnvironmentOptions, MethodOptions};

pub use self::info::{info, scene_info};
pub use self::merge::{merge, MergeArgs, MergeResult};
pub use self::outputs::write_spp_map;
pub use self::render::{render, render_hosted, Host, RenderArgs, RenderReport, RenderResult};

#[derive(Parser, Debug)]
#[command(name = "embrace", version, about = "Monte Carlo path tracer for image-based lighting")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Render a glTF scene to OpenEXR (or a range of its samples to a partial file).
    Render(Box<RenderArgs>),
    /// Add up partial renders of one scene and settings into one image (and partial file).
    Merge(Box<MergeArgs>),
    /// Describe a scene (triangles, meshes, materials, bounds, camera, memory) or what an
    /// OpenEXR image embrace wrote was made from (its header attributes).
    Info(InfoArgs),
    /// Raw ray rates of each compiled backend, BVH build time and memory per triangle.
    Bench(Box<BenchArgs>),
    /// Speed against accuracy: render methods at several budgets, measure error against a reference.
    Compare(Box<crate::compare::CompareArgs>),
}

#[derive(Args, Debug)]
struct BenchArgs {
    /// Scenes [default: a procedural mesh of --triangles triangles, and
    /// ../shared/assets/models/lucy_100k.glb when present].
    scenes: Vec<PathBuf>,
    /// Size of the procedural mesh.
    #[arg(long, default_value_t = 1_000_000)]
    triangles: usize,
    /// The integrator runs' map [default of --env: ../shared/assets/hdri/quarry_01_1k.hdr when present].
    #[command(flatten)]
    environment: EnvironmentOptions,
    /// The integrator's strategy and sampler.
    #[command(flatten)]
    method: MethodOptions,
    /// Camera rays form a SIDE×SIDE grid.
    #[arg(long, default_value_t = 512)]
    side: u32,
    /// Timed passes over each ray set and renders per thread count (the fastest counts; builds: up to 3).
    #[arg(long, default_value_t = 5)]
    repeats: usize,
    /// Integrator image side (pixels).
    #[arg(long, default_value_t = 256)]
    image: u32,
    /// Integrator samples per pixel.
    #[arg(long, default_value_t = 4)]
    spp: u32,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

#[derive(Args, Debug)]
struct InfoArgs {
    /// The scene (.gltf or .glb), or an image (.exr).
    scene: PathBuf,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

/// Runs the command line and returns the process exit code.
pub fn main() -> i32 {
    crate::error::install_panic_hook();
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => return usage_error(e),
    };
    let result = match cli.command {
        // A render stopped by a signal exits as the signal would have ended it: 128 + its number.
        Command::Render(a) => render(&a).map(|r| r.signal.map_or(0, |s| 128 + s)),
        Command::Merge(a) => merge(&a).map(|_| 0),
        Command::Info(a) => info(&a.scene, a.json).map(|_| 0),
        Command::Compare(a) => crate::compare::run(&a).map(|_| 0),
        Command::Bench(a) => bench(*a).map(|_| 0),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("embrace: {e}");
            e.exit_code()
        }
    }
}

/// Prints clap's help or version (exit 0, also into a closed pipe such as `| head -1`), or its
/// error as one line (exit 2).
fn usage_error(e: clap::Error) -> i32 {
    use clap::error::ErrorKind;
    if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
        return match emit(&e.to_string()) {
            Ok(()) => 0,
            Err(e) => {
                eprintln!("embrace: {e}");
                e.exit_code()
            }
        };
    }
    if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
        eprint!("{e}");
        return 2;
    }
    eprintln!("embrace: {} (see embrace --help)", usage_line(&e));
    2
}

/// clap's error as one line, as SPEC section 6 asks: its first paragraph (what is wrong, then
/// the missing argument or the possible values on lines of their own), joined; a "tip:"
/// paragraph (a similar flag that exists, for a misspelt one) joins the line.
pub fn usage_line(e: &clap::Error) -> String {
    let text = e.to_string();
    let mut paragraphs = text.split("\n\n");
    let first = paragraphs.next().unwrap_or("bad arguments").trim_start_matches("error: ");
    let mut line = first.split_whitespace().collect::<Vec<_>>().join(" ");
    for tip in paragraphs.map(str::trim).filter(|p| p.starts_with("tip:")) {
        line.push_str("; ");
        line.push_str(&tip.split_whitespace().collect::<Vec<_>>().join(" "));
    }
    line
}

fn bench(a: BenchArgs) -> Result<()> {
    let scenes = match a.scenes.is_empty() {
        true => crate::bench::default_scenes(&std::env::temp_dir(), a.triangles)?,
        false => a.scenes.clone(),
    };
    let mut environment = a.environment.clone();
    if environment.env.is_none() && !environment.uniform {
        environment.env = crate::bench::default_env();
    }
    let cfg = crate::bench::BenchConfig {
        scenes,
        environment,
        method: a.method.clone(),
        side: a.side.max(4),
        repeats: a.repeats.max(1),
        image: a.image.max(4),
        spp: a.spp.max(1),
    };
    let report = crate::bench::run(&cfg)?;
    if a.json {
        emit(&format!("{}\n", serde_json::to_string_pretty(&report).map_err(Error::internal)?))
    } else {
        emit(&crate::bench::table(&report))
    }
}

/// The command line as given, each argument quoted where a shell would need it (for --stats
/// and the image's metadata).
pub fn command_line() -> String {
    std::env::args()
        .map(|a| {
            let plain = !a.is_empty() && a.chars().all(|c| c.is_ascii_alphanumeric() || "-_./,:=+@%".contains(c));
            if plain {
                a
            } else {
                format!("'{}'", a.replace('\'', "'\\''"))
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// Prints to stdout. A closed pipe (e.g. `| head`) is success: the reader has what it wanted
/// (`print!` would panic on it); any other failure to write is an internal error.
pub(super) fn emit(text: &str) -> Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(Error::internal(format!("writing to stdout: {e}"))),
        _ => Ok(()),
    }
}
