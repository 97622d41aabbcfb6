//! What a partial was rendered from: the bytes of the scene and the map, and every setting that
//! changes the image. Two parts merge, and a checkpoint resumes, only when these agree.
//!
//! In the settings: size, camera index (and the camera flags, where given), strategy, MIS heuristic, sampler (and the strata of
//! stratified and nrooks, which depend on the render's total count; the other samplers' values
//! do not), scrambling, depth, seed, the map's mapping, scale, rotation, sanitising and filter, and the
//! transparency and AOV layers (where given), and the backend — both backends find the same hits wherever they agree on the primitive, but at ties
//! on shared edges they may not (about 0.1 % of pixels of a test scene), so parts of different
//! backends would not merge to the bits of a one-backend render. Thread count, block sizes and
//! time budgets do not change a bit and are left out. The embrace version is part of it too:
//! another version may compute other radiance for the same sample.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use serde_json::{json, Value};

use crate::error::{Error, Result};
use crate::film::aov::Aovs;
use crate::job::RenderJob;
use crate::sampling::SamplerKind;

/// A file an image depends on: its name (for messages) and the BLAKE3 hash of its bytes.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Source {
    /// The file's name as given (not compared).
    pub file: String,
    /// BLAKE3 of its bytes, hex (for a glTF, of its external buffers and images too).
    pub blake3: String,
}

/// Scene, map, settings and version of a render.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Identity {
    /// The embrace version that rendered it.
    pub embrace: String,
    /// The scene.
    pub scene: Source,
    /// The map; none for the uniform sky.
    pub environment: Option<Source>,
    /// Every setting that changes the image, by name.
    pub settings: BTreeMap<String, Value>,
    /// BLAKE3 of the version, the two hashes and the settings: equal exactly when the fields are.
    pub hash: String,
}

impl Identity {
    /// The identity of `job` (reads and hashes its scene and map files).
    pub fn of(job: &RenderJob) -> Result<Identity> {
        Self::of_settings(job, &job.settings)
    }

    /// The identity of `job` rendered with `s` (its settings after an automatic choice).
    pub fn of_settings(job: &RenderJob, s: &crate::integrator::Settings) -> Result<Identity> {
        let mut settings = BTreeMap::new();
        let mut set = |k: &str, v: Value| settings.insert(k.to_string(), v);
        set("width", json!(s.width));
        set("height", json!(s.height));
        set("camera", json!(job.camera_index));
        // Only when given, so that earlier partial files keep their identity.
        if let Some(v) = &job.view {
            set("view", v.clone());
        }
        set("strategy", json!(s.strategy.name()));
        set("mis", json!(s.heuristic.name()));
        set("sampler", json!(s.sampler.name()));
        if matches!(s.sampler, SamplerKind::Stratified | SamplerKind::NRooks) {
            set("strata", json!(s.spp));
        }
        set("scramble", json!(s.scramble));
        // Only when not the default, so that earlier partial files keep their identity.
        if s.light_samples != 1 {
            set("light_samples", json!(s.light_samples));
        }
        // Only where the scene has emitters, the one place it changes the image.
        if job.scene.emissive_triangles().0 > 0 {
            set("edge_rays", json!(s.edge_rays));
        }
        if !s.compensate {
            set("mis_compensation", json!(false));
        }
        set("max_depth", json!(s.max_depth));
        set("seed", json!(s.seed));
        set("backend", json!(job.backend.name()));
        if let Some(a) = s.adaptive {
            set("noise_threshold", json!(a.threshold));
        }
        // Only when set, so that the identities of other renders stay as they were.
        if s.transparent {
            set("transparent", json!(true));
        }
        if !s.aov.is_empty() {
            set("aov", json!(s.aov.names()));
        }
        // Only when set: the sums then hold the guides, which other renders' parts lack.
        if s.denoise_guides {
            set("denoise_guides", json!(true));
        }
        // Only when not the default, so that earlier partial files keep their identity.
        if job.map.is_none() && job.uniform_radiance != 1.0 {
            set("uniform_env_radiance", json!(job.uniform_radiance));
        }
        // Only where it changes the image, so that other renders keep their identity.
        if job.light_scale != 1.0 && !job.scene.lights.is_empty() {
            set("light_scale", json!(job.light_scale));
        }
        if let Some(m) = &job.map {
            set("env_mapping", json!(m.mapping.name()));
            set("env_scale", json!(m.scale));
            set("env_rotate", json!(m.rotate));
            set("env_sanitize", json!(m.sanitize));
            set("env_filter", json!(m.filter.name()));
        }
        let scene = Source { file: job.scene.path.display().to_string(), blake3: hash_scene(&job.scene.path)? };
        let environment = match &job.map {
            None => None,
            Some(m) => {
                Some(Source { file: m.path.display().to_string(), blake3: hash_files(std::slice::from_ref(&m.path))? })
            }
        };
        Ok(Identity::new(env!("CARGO_PKG_VERSION").to_string(), scene, environment, settings))
    }

    /// The AOV layers the render keeps (its `--aov`; none when unset), for `merge` to write.
    pub fn aovs(&self) -> std::result::Result<Aovs, String> {
        match self.settings.get("aov") {
            None => Ok(Aovs::NONE),
            Some(Value::Array(names)) => {
                let names: Vec<&str> = names.iter().filter_map(Value::as_str).collect();
                Aovs::parse(&names.join(",")).map_err(|e| format!("corrupt partial file: its aov setting: {e}"))
            }
            Some(v) => Err(format!("corrupt partial file: an aov setting of {v}")),
        }
    }

    /// Whether the render kept first-hit sums: a first-hit `--aov` layer, or `--denoise`'s guides.
    pub fn first_hit_sums(&self) -> std::result::Result<bool, String> {
        Ok(self.aovs()?.needs_sums() || self.denoise_guides())
    }

    /// Whether the render kept the denoiser's albedo and normal guides (`--denoise`).
    pub fn denoise_guides(&self) -> bool {
        self.settings.get("denoise_guides") == Some(&Value::Bool(true))
    }

    /// An identity of these fields, with its hash.
    pub fn new(
        embrace: String,
        scene: Source,
        environment: Option<Source>,
        settings: BTreeMap<String, Value>,
    ) -> Identity {
        let mut id = Identity { embrace, scene, environment, settings, hash: String::new() };
        id.hash = id.compute_hash();
        id
    }

    /// BLAKE3 over the fields that are compared (file names are not).
    pub fn compute_hash(&self) -> String {
        let canonical = json!({
            "embrace": self.embrace,
            "scene": self.scene.blake3,
            "environment": self.environment.as_ref().map(|e| &e.blake3),
            "settings": self.settings,
        });
        blake3::hash(canonical.to_string().as_bytes()).to_hex().to_string()
    }

    /// What differs when `theirs` (of `b`, a file or "this render") is not the render `self`
    /// (of `a`) is, in words naming both; None when they are the same render.
    pub fn difference(&self, a: &str, theirs: &Identity, b: &str) -> Option<String> {
        if self.embrace != theirs.embrace {
            return Some(format!("rendered by embrace {} in {b}, {} in {a}", theirs.embrace, self.embrace));
        }
        if self.scene.blake3 != theirs.scene.blake3 {
            let short = |h: &str| h.chars().take(12).collect::<String>();
            return Some(format!(
                "rendered from other scene bytes ({} has BLAKE3 {}… in {b}, {}… in {a})",
                theirs.scene.file,
                short(&theirs.scene.blake3),
                short(&self.scene.blake3)
            ));
        }
        match (&self.environment, &theirs.environment) {
            (None, None) => {}
            (Some(x), Some(y)) if x.blake3 == y.blake3 => {}
            (Some(x), Some(y)) => {
                return Some(format!("lit by other map bytes ({} in {b}, {} in {a})", y.file, x.file));
            }
            (None, Some(y)) => return Some(format!("lit by {} in {b}, by the uniform sky in {a}", y.file)),
            (Some(x), None) => return Some(format!("lit by the uniform sky in {b}, by {} in {a}", x.file)),
        }
        let keys: std::collections::BTreeSet<&String> = self.settings.keys().chain(theirs.settings.keys()).collect();
        let diffs: Vec<String> = keys
            .into_iter()
            .filter(|k| self.settings.get(*k) != theirs.settings.get(*k))
            .map(|k| {
                let show = |v: Option<&Value>| v.map_or("(unset)".to_string(), |v| v.to_string().replace('"', ""));
                format!("{k} {} in {b}, {} in {a}", show(theirs.settings.get(k)), show(self.settings.get(k)))
            })
            .collect();
        if !diffs.is_empty() {
            return Some(format!("other settings: {}", diffs.join(", ")));
        }
        (self.hash != theirs.hash).then(|| "another identity hash".to_string())
    }
}

/// BLAKE3 of a glTF file's bytes followed by those of each external buffer and image it names
/// (a data: URI is inside the file already), in the document's order.
fn hash_scene(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| Error::file(path, format!("cannot read: {e}")))?;
    let doc = gltf::Gltf::from_slice_without_validation(&bytes).map_err(|e| Error::file(path, e))?;
    let base = path.parent().unwrap_or(Path::new("."));
    let uris = doc
        .buffers()
        .filter_map(|b| match b.source() {
            gltf::buffer::Source::Uri(u) => Some(u),
            gltf::buffer::Source::Bin => None,
        })
        .chain(doc.images().filter_map(|i| match i.source() {
            gltf::image::Source::Uri { uri, .. } => Some(uri),
            gltf::image::Source::View { .. } => None,
        }));
    let mut files = vec![path.to_path_buf()];
    files.extend(uris.filter_map(|u| external(base, u)));
    hash_files(&files)
}

/// The file an external URI names, as the glTF importer resolves it; None for data: URIs.
fn external(base: &Path, uri: &str) -> Option<PathBuf> {
    if uri.contains(':') {
        return uri.strip_prefix("file://").or_else(|| uri.strip_prefix("file:")).map(PathBuf::from);
    }
    let decoded = urlencoding::decode(uri).map(|c| c.into_owned()).unwrap_or_else(|_| uri.to_string());
    Some(base.join(decoded))
}

/// BLAKE3 over the files' lengths and bytes, in order, hex.
fn hash_files(files: &[PathBuf]) -> Result<String> {
    let mut h = blake3::Hasher::new();
    for f in files {
        let mut file = std::fs::File::open(f).map_err(|e| Error::file(f, format!("cannot read: {e}")))?;
        let len = file.metadata().map(|m| m.len()).unwrap_or(0);
        h.update(&len.to_le_bytes());
        std::io::copy(&mut file, &mut h).map_err(|e| Error::file(f, format!("cannot read: {e}")))?;
    }
    Ok(h.finalize().to_hex().to_string())
}
