//! A render job: the scene, its environment, the settings and the backend, built once from the
//! command line's typed option groups. `render`, `compare` and `bench` all reach the integrator
//! this way; the groups are flattened into each subcommand's arguments, so a flag is declared
//! once for every command that takes it.
//!
//! The way of the data: flags → option groups ([`ImageOptions`], [`EnvironmentOptions`],
//! [`RenderOptions`] = [`MethodOptions`] + [`TraceOptions`] + seed and backend) and a
//! [`Budget`] → [`RenderJob`] (scene, environment, [`Settings`], backend) → an
//! [`Integrator`] on the backend's BVH → tiles → paths → film.

use std::path::{Path, PathBuf};

use clap::Args;
use glam::Vec3;

use crate::accel::{self, Accel, Backend};
use crate::choice::{parse_pick, Pick};
use crate::env::{Environment, Filter, Mapping};
use crate::error::{Error, Result};
use crate::integrator::{
    all_cores, Adaptive, Budget, Heuristic, Integrator, Progress, Progressive, Settings, Strategy, DEFAULT_MAX_DEPTH,
    PROGRESSIVE_STRATA,
};
use crate::sampling::SamplerKind;
use crate::scene::{Camera, Scene, MAX_COORDINATE};
use crate::Rgb;

/// What the image is: its size and the camera it is seen through.
#[derive(Args, Clone, Debug, PartialEq)]
pub struct ImageOptions {
    /// Image width in pixels.
    #[arg(long, default_value_t = 512)]
    pub width: u32,
    /// Image height in pixels.
    #[arg(long, default_value_t = 512)]
    pub height: u32,
    /// Index of the glTF camera to use (in node order).
    #[arg(long, conflicts_with = "eye")]
    pub camera: Option<usize>,
    /// Camera position: with --target, replaces the file's camera by a perspective one.
    #[arg(long, value_name = "X,Y,Z", requires = "target", value_parser = parse_point, allow_hyphen_values = true)]
    pub eye: Option<Vec3>,
    /// The point the camera looks at (with --eye).
    #[arg(long, value_name = "X,Y,Z", requires = "eye", value_parser = parse_point, allow_hyphen_values = true)]
    pub target: Option<Vec3>,
    /// The image's up direction for --eye/--target [default: 0,1,0].
    #[arg(long, value_name = "X,Y,Z", requires = "eye", value_parser = parse_point, allow_hyphen_values = true)]
    pub up: Option<Vec3>,
    /// Vertical field of view in degrees: of the --eye/--target camera [default: 40], else it
    /// replaces the file's (perspective) camera's, or the default framing's.
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    pub fov: Option<f32>,
}

/// `X,Y,Z`: three finite numbers within the coordinates a scene may have.
fn parse_point(text: &str) -> std::result::Result<Vec3, String> {
    let v: Vec<f32> = text
        .split(',')
        .map(|c| c.trim().parse::<f32>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| format!("need X,Y,Z, three numbers separated by commas (e.g. 0,1.5,4), not {text:?}"))?;
    match v[..] {
        [x, y, z] if v.iter().all(|c| c.is_finite() && c.abs() <= MAX_COORDINATE) => Ok(Vec3::new(x, y, z)),
        [_, _, _] => Err(format!("{text:?}: each coordinate must be finite and within ±{MAX_COORDINATE:e}")),
        _ => Err(format!("need X,Y,Z, three numbers separated by commas (e.g. 0,1.5,4), not {text:?}")),
    }
}

impl ImageOptions {
    /// `width`×`height` through the scene's first camera.
    pub fn new(width: u32, height: u32) -> Self {
        ImageOptions { width, height, camera: None, eye: None, target: None, up: None, fov: None }
    }

    /// The camera to render `scene` with: `--eye/--target/--up/--fov`, else the file's camera
    /// (`--camera`, else the first) with `--fov` applied, else the default framing.
    pub fn camera_of(&self, scene: &Scene) -> Result<Camera> {
        let yfov = match self.fov {
            Some(f) if f.is_finite() && f > 0.0 && f < 180.0 => Some(f.to_radians()),
            Some(f) => {
                return Err(Error::input(format!("--fov {f}: need a vertical field of view in (0, 180) degrees")))
            }
            None => None,
        };
        let aspect = self.width as f32 / self.height.max(1) as f32;
        let (Some(eye), Some(target)) = (self.eye, self.target) else {
            return scene.view(self.camera, aspect, yfov);
        };
        let up = self.up.unwrap_or(Vec3::Y);
        Camera::look_at(eye, target, up, yfov.unwrap_or(DEFAULT_FOV_DEG.to_radians())).ok_or_else(|| {
            Error::input(format!(
                "--eye {eye} --target {target} --up {up}: the eye must differ from the target, and up must not lie along the view"
            ))
        })
    }

    /// The camera flags that replace or change the file's camera, for a partial's identity
    /// (None when the file's camera or the default framing is used as it is).
    pub fn view_json(&self) -> Option<serde_json::Value> {
        (self.eye.is_some() || self.fov.is_some()).then(|| {
            serde_json::json!({
                "eye": self.eye.map(|v| v.to_array()),
                "target": self.target.map(|v| v.to_array()),
                "up": self.up.map(|v| v.to_array()),
                "fov": self.fov,
            })
        })
    }
}

/// The vertical field of view of an `--eye/--target` camera without `--fov`, and of the default
/// framing, in degrees.
pub const DEFAULT_FOV_DEG: f32 = 40.0;

/// The `--env*` flags and `--light-scale`: which map lights the scene, how it is placed, and how
/// strong the scene's punctual lights are.
#[derive(Args, Clone, Debug, Default, PartialEq)]
pub struct EnvironmentOptions {
    /// Environment map (.hdr or .exr); overrides the scene's extras.environment.
    #[arg(long = "env", value_name = "FILE")]
    pub env: Option<PathBuf>,
    /// How the map covers the sphere [default: the scene's, else latlong].
    #[arg(long = "env-mapping", value_name = "MAPPING", value_enum)]
    pub mapping: Option<Mapping>,
    /// Radiance scale of the map.
    #[arg(long = "env-scale", value_name = "S", allow_hyphen_values = true)]
    pub scale: Option<f32>,
    /// Rotation of the map about +Y, degrees.
    #[arg(long = "env-rotate", value_name = "DEG", allow_hyphen_values = true)]
    pub rotate: Option<f32>,
    /// Zero non-finite or negative texels instead of refusing the map.
    #[arg(long = "env-sanitize")]
    pub sanitize: bool,
    /// How radiance is looked up: bilinear between texel centres (seam, poles, cube edges and
    /// the angular disk handled), or nearest (the texel containing the point, the
    /// piecewise-constant map that exact references use). Sampling stays unbiased either way.
    #[arg(long = "env-filter", value_name = "FILTER", value_enum, default_value_t)]
    pub filter: Filter,
    /// Light the scene by the uniform sky of radiance 1 (--env-scale S: radiance S), whatever map
    /// the scene names.
    #[arg(long = "uniform-env", conflicts_with = "env")]
    pub uniform: bool,
    /// Multiplies the intensity of the scene's KHR_lights_punctual point, spot and directional
    /// lights (not emissive surfaces, not the map) [default: 1].
    #[arg(long = "light-scale", value_name = "S", allow_hyphen_values = true)]
    pub light_scale: Option<f32>,
}

/// How light is gathered and sampled.
#[derive(Args, Clone, Debug, PartialEq, Eq)]
pub struct MethodOptions {
    /// Light-gathering strategy: bsdf, env, mis, or auto (chosen by short pilot renders).
    #[arg(long, value_name = "STRATEGY", default_value_t, value_parser = parse_strategy)]
    pub strategy: Pick<Strategy>,
    /// MIS heuristic.
    #[arg(long = "mis", value_name = "HEURISTIC", value_enum, default_value_t)]
    pub heuristic: Heuristic,
    /// Sample generator: random, stratified, nrooks, halton, sobol, or auto (chosen by pilots).
    #[arg(long, value_name = "SAMPLER", default_value_t, value_parser = parse_sampler)]
    pub sampler: Pick<SamplerKind>,
    /// Under `mis`, draw light samples by the map's luminance rather than by its compensated
    /// luminance max(0, Y − mean) (Karlík et al. 2019), to see what compensation gains.
    #[arg(long)]
    pub no_mis_compensation: bool,
    /// Light samples (and shadow rays) at each path's first surface hit, each weighted as one of
    /// N (later hits draw one), or auto: 1, 2 or 4, chosen by short pilot renders.
    #[arg(long, value_name = "N|auto", default_value = "1", value_parser = parse_light_samples)]
    pub light_samples: Pick<u32>,
    /// Camera rays per path in pixels where an emitter's edge is seen (probed at the pixel's
    /// corners and centre): the light seen directly is their mean, the path goes on from one.
    /// 1 turns them off.
    #[arg(long = "edge-rays", value_name = "K", default_value_t = crate::integrator::DEFAULT_EDGE_RAYS)]
    pub edge_rays: u32,
    /// Use the same sample sequence in every pixel (shows the artefact decorrelation removes).
    #[arg(long)]
    pub no_scramble: bool,
}

impl Default for MethodOptions {
    /// The command line's defaults.
    fn default() -> Self {
        MethodOptions {
            strategy: Pick::default(),
            heuristic: Heuristic::default(),
            sampler: Pick::default(),
            no_mis_compensation: false,
            light_samples: Pick::Fixed(1),
            edge_rays: crate::integrator::DEFAULT_EDGE_RAYS,
            no_scramble: false,
        }
    }
}

/// `--light-samples`' parser: `auto` or a whole number (its range is checked with the settings).
fn parse_light_samples(text: &str) -> Result<Pick<u32>> {
    let text = text.trim();
    if text.eq_ignore_ascii_case("auto") {
        return Ok(Pick::Auto);
    }
    text.parse().map(Pick::Fixed).map_err(|_| Error::input(format!("'{text}': expected a whole number or auto")))
}

fn parse_strategy(text: &str) -> Result<Pick<Strategy>> {
    parse_pick("strategy", text)
}

fn parse_sampler(text: &str) -> Result<Pick<SamplerKind>> {
    parse_pick("sampler", text)
}

/// Samples per pixel that `sampler`'s strata are built for ([`Settings::spp`]): whole sets of
/// [`PROGRESSIVE_STRATA`] for adaptive stratified and nrooks renders, else [`Budget::strata`].
pub fn strata(budget: Budget, sampler: SamplerKind, adaptive: bool) -> u32 {
    match sampler {
        SamplerKind::Stratified | SamplerKind::NRooks if adaptive => PROGRESSIVE_STRATA,
        _ => budget.strata(sampler),
    }
}

/// How far paths go and how many threads trace them.
#[derive(Args, Clone, Debug, PartialEq, Eq)]
pub struct TraceOptions {
    /// Maximum number of surface interactions per path.
    #[arg(long, default_value_t = DEFAULT_MAX_DEPTH)]
    pub max_depth: u32,
    /// Worker threads [default: all cores].
    #[arg(long)]
    pub threads: Option<usize>,
}

impl Default for TraceOptions {
    fn default() -> Self {
        TraceOptions { max_depth: DEFAULT_MAX_DEPTH, threads: None }
    }
}

/// Everything about a render besides the image and the environment.
#[derive(Args, Clone, Debug, Default, PartialEq)]
pub struct RenderOptions {
    /// Strategy and sampler.
    #[command(flatten)]
    pub method: MethodOptions,
    /// Depth and threads.
    #[command(flatten)]
    pub trace: TraceOptions,
    /// Seed of every random stream.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Intersection backend [default: the first compiled].
    #[arg(long, value_enum)]
    pub backend: Option<Backend>,
    /// Adaptive sampling: a pixel stops once the standard error of the mean luminance over its
    /// 3×3 window is below T times max(that mean, 10 % of the image's mean), after at least 16
    /// samples; --spp is the cap (or --time the budget).
    #[arg(long, value_name = "T", allow_hyphen_values = true)]
    pub noise_threshold: Option<f64>,
    /// Camera rays that escape add 0 instead of the map's radiance, so that R, G, B are
    /// premultiplied by the alpha channel A (later bounces still see the map as light).
    #[arg(long)]
    pub transparent: bool,
}

/// A scene ready to render: loaded, lit, with checked settings and a compiled backend.
pub struct RenderJob {
    /// The scene.
    pub scene: Scene,
    /// The environment that lights it.
    pub environment: Environment,
    /// The map file, when a map (not the uniform sky) lights the scene.
    pub environment_file: Option<PathBuf>,
    /// The map and how it is placed, when a map lights the scene (what a partial's identity names).
    pub map: Option<MapChoice>,
    /// `--camera`: the index of the glTF camera, if one was chosen.
    pub camera_index: Option<usize>,
    /// `--eye/--target/--up/--fov`, where given (see [`ImageOptions::view_json`]).
    pub view: Option<serde_json::Value>,
    /// Texels zeroed: by `--env-sanitize`, or slightly negative ones that carry too little of the
    /// map's power to matter (see [`crate::env::load::NEGATIVE_POWER_TOLERANCE`]).
    pub texels_zeroed: usize,
    /// `--uniform-env`: the uniform sky was asked for (no warning that no map was named).
    pub uniform_requested: bool,
    /// The radiance of the uniform sky, where it lights the scene: `--env-scale`, else 1; 0 for
    /// the black default of a scene with lights ([`RenderJob::black_default`]).
    pub uniform_radiance: f32,
    /// No map was named and the scene has lights (emissive surfaces or punctual lights), so its
    /// environment is black (SPEC section 3): no warning about the sky, no fallback note.
    pub black_default: bool,
    /// `--light-scale`: the factor the punctual lights' intensities were multiplied by at load.
    pub light_scale: f32,
    /// Everything that decides the image besides scene and environment, the camera included.
    pub settings: Settings,
    /// The backend that traces the rays.
    pub backend: Backend,
    /// What the render may spend.
    pub budget: Budget,
    /// `--strategy auto` / `--sampler auto`: which of the two pilot renders choose (the
    /// settings hold mis and sobol until they have).
    pub auto: AutoRequest,
}

/// Which choices are left to pilot renders.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct AutoRequest {
    /// `--strategy auto`.
    pub strategy: bool,
    /// `--sampler auto`.
    pub sampler: bool,
    /// `--light-samples auto`.
    pub light_samples: bool,
}

impl AutoRequest {
    /// True when anything is left to choose.
    pub fn any(self) -> bool {
        self.strategy || self.sampler || self.light_samples
    }
}

impl RenderJob {
    /// Loads `scene` and its environment and checks every option, failing with an input error
    /// (exit 2) that names the flag or file at fault.
    pub fn load(
        scene: &Path,
        image: &ImageOptions,
        environment: &EnvironmentOptions,
        render: &RenderOptions,
        budget: Budget,
    ) -> Result<Self> {
        // What can be checked without reading a file fails before anything is read.
        let backend = render.backend.unwrap_or_default();
        backend.check_compiled()?;
        environment.check()?;
        let mut scene = Scene::load(scene)?;
        let light_scale = environment.light_scale.unwrap_or(1.0);
        scene.scale_punctual_lights(light_scale);
        let camera = image.camera_of(&scene)?;
        let method = &render.method;
        let auto = AutoRequest {
            strategy: method.strategy.is_auto(),
            sampler: method.sampler.is_auto(),
            light_samples: method.light_samples.is_auto(),
        };
        let (strategy, sampler) = (method.strategy.or(Strategy::Mis), method.sampler.or(SamplerKind::Sobol));
        let adaptive = render.noise_threshold.map(|threshold| Adaptive { threshold });
        check_cap(budget, sampler, adaptive.is_some())?;
        let settings = Settings {
            max_depth: render.trace.max_depth,
            strategy,
            heuristic: method.heuristic,
            compensate: !method.no_mis_compensation,
            light_samples: method.light_samples.or(1),
            edge_rays: method.edge_rays,
            sampler,
            scramble: !method.no_scramble,
            seed: render.seed,
            threads: render.trace.threads.unwrap_or_else(all_cores),
            adaptive,
            transparent: render.transparent,
            ..Settings::new(camera, image.width, image.height, strata(budget, sampler, adaptive.is_some()))
        };
        settings.validate()?;
        let map = environment.choose(&scene);
        let uniform_requested = environment.uniform;
        let black_default = map.is_none() && !uniform_requested && scene.has_lights();
        let uniform_radiance = if black_default { 0.0 } else { environment.scale.unwrap_or(1.0) };
        let (environment_file, environment, texels_zeroed) = match &map {
            None => (None, Environment::uniform(Rgb::splat(uniform_radiance)), 0),
            Some(map) => {
                let (env, zeroed) = Environment::load_filtered(
                    &map.path,
                    map.mapping,
                    map.scale,
                    map.rotate,
                    map.sanitize,
                    map.filter,
                )?;
                (Some(map.path.clone()), env, zeroed)
            }
        };
        Ok(RenderJob {
            scene,
            environment,
            environment_file,
            map,
            camera_index: image.camera,
            view: image.view_json(),
            texels_zeroed,
            uniform_requested,
            uniform_radiance,
            black_default,
            light_scale,
            settings,
            backend,
            budget,
            auto,
        })
    }

    /// What the user must know before the render, whatever `--quiet` says: the scene's warnings
    /// and notes, texels the map lost, the default sky, and a strategy that fell back.
    pub fn notes(&self) -> Vec<String> {
        let mut out: Vec<String> = self.scene.warnings.iter().map(|w| format!("warning: {w}")).collect();
        out.extend(self.scene.features.notes.iter().map(|n| format!("note: {n}")));
        match (&self.environment_file, self.texels_zeroed, self.map.as_ref().is_some_and(|m| m.sanitize)) {
            (Some(p), n @ 1.., true) => out.push(format!("{}: --env-sanitize zeroed {n} texel(s)", p.display())),
            (Some(p), n @ 1.., false) => out.push(format!(
                "warning: {}: {n} texel(s) slightly negative (together at most {} of the map's power, as lossy EXR compression leaves them) were zeroed",
                p.display(),
                crate::env::load::NEGATIVE_POWER_TOLERANCE
            )),
            _ => {}
        }
        if self.map.is_none() && !self.uniform_requested && !self.black_default {
            out.push(format!(
                "warning: {}: no environment map (no --env, no extras.environment): lit by the default uniform sky of radiance {}",
                self.scene.path.display(),
                self.uniform_radiance
            ));
        }
        let s = &self.settings;
        // A lit scene's black default sky has nothing to sample by design; saying so is noise.
        if !self.black_default
            && crate::integrator::Gathering::new(s.strategy, s.heuristic, s.compensate, &self.environment).fell_back()
        {
            out.push(format!(
                "note: the environment has zero total luminance, so --strategy {} falls back to BRDF sampling",
                s.strategy
            ));
        }
        out
    }

    /// The job with `strategy` and `sampler` (a pilot's choice), its strata made for them.
    pub fn with_method(&mut self, strategy: Strategy, sampler: SamplerKind) -> Result<()> {
        check_cap(self.budget, sampler, self.settings.adaptive.is_some())?;
        self.settings.strategy = strategy;
        self.settings.sampler = sampler;
        self.settings.spp = strata(self.budget, sampler, self.settings.adaptive.is_some());
        Ok(())
    }

    /// The backend's BVH over the scene.
    pub fn accel(&self) -> Result<Box<dyn Accel + '_>> {
        accel::build(&self.scene, self.backend)
    }

    /// The integrator of this job's scene and environment on `accel` with `settings` (the job's
    /// own, or a variant of them: another method, seed or thread count).
    pub fn integrator<'a>(&'a self, accel: &'a dyn Accel, settings: Settings) -> Result<Integrator<'a>> {
        Integrator::new(&self.scene, accel, &self.environment, settings)
    }

    /// Renders the job as it was asked for.
    pub fn render(&self, accel: &dyn Accel, progress: &(dyn Fn(Progress) + Sync)) -> Result<Progressive> {
        self.integrator(accel, self.settings.clone())?.run(self.budget, progress)
    }
}

/// Refuses an adaptive stratified or nrooks cap that is not a whole number of their sets.
pub fn check_cap(budget: Budget, sampler: SamplerKind, adaptive: bool) -> Result<()> {
    let stratified = matches!(sampler, SamplerKind::Stratified | SamplerKind::NRooks);
    match budget {
        Budget::Spp(n) if adaptive && stratified && n % PROGRESSIVE_STRATA != 0 => Err(Error::input(format!(
            "--spp {n} with --noise-threshold and --sampler {sampler}: the cap must be a multiple of {PROGRESSIVE_STRATA} (its pixels stop after whole stratified sets of {PROGRESSIVE_STRATA})"
        ))),
        _ => Ok(()),
    }
}

/// A map chosen by the flags and the scene.
#[derive(Clone, Debug, PartialEq)]
pub struct MapChoice {
    /// The map file.
    pub path: PathBuf,
    /// How it covers the sphere.
    pub mapping: Mapping,
    /// Its radiance scale.
    pub scale: f32,
    /// Its rotation about +Y, degrees.
    pub rotate: f32,
    /// Whether non-finite or negative texels are zeroed.
    pub sanitize: bool,
    /// How its radiance is looked up.
    pub filter: Filter,
}

impl EnvironmentOptions {
    /// Refuses a bad `--env-scale` or `--env-rotate` even when no map is used, so that a bad
    /// value never passes unnoticed (the scene's own values are checked when it is loaded).
    fn check(&self) -> Result<()> {
        if let Some(scale) = self.scale.filter(|s| !s.is_finite() || *s < 0.0) {
            return Err(Error::input(format!("--env-scale {scale}: must be a finite number ≥ 0")));
        }
        if self.rotate.is_some_and(|r| !r.is_finite()) {
            return Err(Error::input("--env-rotate must be finite"));
        }
        if let Some(scale) = self.light_scale.filter(|s| !s.is_finite() || *s < 0.0) {
            return Err(Error::input(format!("--light-scale {scale}: must be a finite number ≥ 0")));
        }
        Ok(())
    }

    /// The map that lights the scene: `--env` and its flags, else the scene's
    /// `extras.environment` (each of its values overridden by a flag), else none (the uniform
    /// furnace of radiance 1, also with `--uniform-env`, or the black default of a scene with
    /// lights).
    fn choose(&self, scene: &Scene) -> Option<MapChoice> {
        if self.uniform {
            return None;
        }
        // The scene's values only describe the scene's own map.
        let from_scene = if self.env.is_none() { scene.environment.as_ref() } else { None };
        let path = self.env.clone().or_else(|| from_scene.map(|e| e.path.clone()))?;
        Some(MapChoice {
            path,
            mapping: self.mapping.or_else(|| from_scene.and_then(|e| e.mapping)).unwrap_or_default(),
            scale: self.scale.or_else(|| from_scene.and_then(|e| e.scale)).unwrap_or(1.0),
            rotate: self.rotate.or_else(|| from_scene.and_then(|e| e.rotate_deg)).unwrap_or(0.0),
            sanitize: self.sanitize,
            filter: self.filter,
        })
    }
}
