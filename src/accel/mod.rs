//! Ray intersection behind one small trait, with two interchangeable backends.
//!
//! Both backends only *find* the closest primitive; the hit distance, barycentrics and geometric
//! normal are then recomputed here from the scene's own vertex data by one routine, so the two
//! backends give bit-identical hits whenever they agree on the primitive. Alpha cut-outs are
//! decided the same way, by one safe function ([`cut_out`]) both backends call for every
//! candidate hit on a masked geometry (Embree from a filter function, obvhs in its traversal).

use glam::Vec3;

use crate::error::{Error, Result};
pub use crate::scene::RAY_LIMIT;
use crate::scene::{Mesh, Scene};

#[cfg(feature = "embree")]
pub mod embree;
#[cfg(feature = "obvhs")]
pub mod obvhs;

/// A ray segment `org + t·dir` for t in `[tnear, tfar]`; `dir` need not be unit length.
#[derive(Clone, Copy, Debug)]
pub struct Ray {
    /// Origin.
    pub org: Vec3,
    /// Direction.
    pub dir: Vec3,
    /// Smallest accepted t.
    pub tnear: f32,
    /// Largest accepted t.
    pub tfar: f32,
}

impl Ray {
    /// The ray `org + t·dir`, t ∈ [0, ∞).
    pub fn new(org: Vec3, dir: Vec3) -> Self {
        Ray { org, dir, tnear: 0.0, tfar: f32::INFINITY }
    }

    /// Whether a backend may trace it: every origin and direction component within ±[`RAY_LIMIT`]
    /// (so finite), and tnear, tfar not NaN — Embree's own `ray.valid()`, which Debian's build
    /// asserts (aborting the process) on every ray.
    #[inline]
    pub fn is_valid(&self) -> bool {
        // Four-wide: a handful of instructions on the hot path (`!(x <= limit)` also catches NaN).
        let limit = glam::Vec3A::splat(RAY_LIMIT);
        let org = glam::Vec3A::from(self.org).abs().cmple(limit);
        let dir = glam::Vec3A::from(self.dir).abs().cmple(limit);
        (org & dir).all() && !self.tnear.is_nan() && !self.tfar.is_nan()
    }
}

/// The closest hit: p = (1 − u − v)·v0 + u·v1 + v·v2 of triangle `prim` of mesh `geom`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Ray parameter of the hit.
    pub t: f32,
    /// Mesh index in [`Scene::meshes`].
    pub geom: u32,
    /// Triangle index within the mesh.
    pub prim: u32,
    /// Barycentric weight of v1.
    pub u: f32,
    /// Barycentric weight of v2.
    pub v: f32,
    /// Unit geometric normal (v1 − v0) × (v2 − v0), normalised; counter-clockwise faces outward.
    pub ng: Vec3,
}

/// A ray-intersection backend: closest hit and any-hit occlusion over `[tnear, tfar]`, back faces
/// included. Implementations are shared by all rendering threads.
pub trait Accel: Send + Sync {
    /// The closest hit along the ray, if any.
    fn intersect(&self, ray: &Ray) -> Option<Hit>;
    /// Whether anything blocks the segment.
    fn occluded(&self, ray: &Ray) -> bool;
    /// Closest hits of up to [`PACKET`] coherent rays traced together; `out[i]` is exactly what
    /// `intersect(&rays[i])` returns (backends without packets trace them one by one).
    fn intersect_packet(&self, rays: &[Ray], out: &mut [Option<Hit>]) {
        for (r, o) in rays.iter().zip(out.iter_mut()) {
            *o = self.intersect(r);
        }
    }
    /// Closest hits of a batch of rays of any coherence (a wavefront's bounce rays): `out[i]` is
    /// exactly what `intersect(&rays[i])` returns. The default traces them one by one; a
    /// backend overrides it where batching pays.
    fn intersect_batch(&self, rays: &[Ray], out: &mut [Option<Hit>]) {
        for (r, o) in rays.iter().zip(out.iter_mut()) {
            *o = self.intersect(r);
        }
    }
    /// Occlusion of a batch of segments: `out[i]` = `occluded(&rays[i])` (one by one by default).
    fn occluded_batch(&self, rays: &[Ray], out: &mut [bool]) {
        for (r, o) in rays.iter().zip(out.iter_mut()) {
            *o = self.occluded(r);
        }
    }
    /// Whether [`Accel::intersect_packet`] is faster than single rays for coherent rays.
    fn has_packets(&self) -> bool {
        false
    }
    /// `"embree"` or `"obvhs"`.
    fn name(&self) -> &'static str;
    /// Bytes the backend holds beyond the scene's own arrays (its BVH).
    fn memory_bytes(&self) -> usize;
    /// Called once on every thread that will trace rays (Embree wants FTZ/DAZ set per thread).
    fn prepare_thread(&self) {}
    /// The Embree version string, or None for other backends.
    fn version(&self) -> Option<String> {
        None
    }
}

/// Rays per packet in [`Accel::intersect_packet`].
pub const PACKET: usize = 16;

/// The intersection backends of `--backend`, compiled or not (see [`COMPILED`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, clap::ValueEnum)]
pub enum Backend {
    /// Intel Embree, through our bindgen bindings (cargo feature `embree`).
    Embree,
    /// The pure-Rust BVH of the `obvhs` crate (cargo feature `obvhs`).
    Obvhs,
}

crate::choice::named_choice!(Backend, "backend");

/// The backends this binary was compiled with, in order of preference.
pub const COMPILED: &[Backend] = &[
    #[cfg(feature = "embree")]
    Backend::Embree,
    #[cfg(feature = "obvhs")]
    Backend::Obvhs,
];

impl Default for Backend {
    /// The first compiled backend (`--backend`'s default).
    fn default() -> Self {
        COMPILED.first().copied().unwrap_or(Backend::Obvhs)
    }
}

impl Backend {
    /// Ok when this binary has the backend; else an input error that names its cargo feature.
    pub fn check_compiled(self) -> Result<()> {
        if COMPILED.contains(&self) {
            return Ok(());
        }
        let compiled: Vec<String> = COMPILED.iter().map(|b| b.name()).collect();
        Err(Error::input(format!(
            "--backend {self}: this binary was built without the `{self}` cargo feature (rebuild with `--features {self}`; compiled: {})",
            compiled.join(", ")
        )))
    }
}

/// Builds `backend` over the scene (an input error when it was not compiled).
pub fn build(scene: &Scene, backend: Backend) -> Result<Box<dyn Accel + '_>> {
    backend.check_compiled()?;
    match backend {
        #[cfg(feature = "embree")]
        Backend::Embree => Ok(Box::new(embree::EmbreeAccel::new(scene)?)),
        #[cfg(feature = "obvhs")]
        Backend::Obvhs => Ok(Box::new(obvhs::ObvhsAccel::new(scene)?)),
        #[allow(unreachable_patterns)]
        _ => Err(Error::internal(format!("backend {backend} listed as compiled but not built"))),
    }
}

/// Möller–Trumbore against one triangle: `(t, u, v)` when the ray hits it inside `[tnear, tfar]`.
///
/// Both backends use this for the final answer so that their hits agree to the bit.
#[inline]
pub fn intersect_triangle(ray: &Ray, p0: Vec3, p1: Vec3, p2: Vec3) -> Option<(f32, f32, f32)> {
    let e1 = p1 - p0;
    let e2 = p2 - p0;
    let pv = ray.dir.cross(e2);
    let det = e1.dot(pv);
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let inv = 1.0 / det;
    let tv = ray.org - p0;
    let u = tv.dot(pv) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let qv = tv.cross(e1);
    let v = ray.dir.dot(qv) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = e2.dot(qv) * inv;
    (t >= ray.tnear && t <= ray.tfar).then_some((t, u, v))
}

/// The full hit record for triangle `prim` of `mesh`, or None if the shared test says miss.
#[inline]
pub fn refine_hit(mesh: &Mesh, geom: u32, prim: u32, ray: &Ray) -> Option<Hit> {
    let [p0, p1, p2] = mesh.triangle(prim as usize);
    let (t, u, v) = intersect_triangle(ray, p0, p1, p2)?;
    let ng = (p1 - p0).cross(p2 - p0).normalize_or_zero();
    Some(Hit { t, geom, prim, u, v, ng })
}

/// Whether the hit of `ray` on triangle `prim` of mesh `geom` lies in a cut-out ([`Scene::cut_out`]),
/// decided at the barycentrics of [`intersect_triangle`] over `[tnear, ∞)` — never a backend's own —
/// so that both backends cut out the same points; `fallback` (the backend's u, v) stands in only
/// where the shared test misses a hit the backend found (a grazing edge, as in the refinement).
#[inline]
pub fn cut_out(scene: &Scene, geom: u32, prim: u32, ray: &Ray, fallback: (f32, f32)) -> bool {
    if scene.cutout(geom).is_none() {
        return false;
    }
    let [p0, p1, p2] = scene.meshes[geom as usize].triangle(prim as usize);
    // The backends' current tfar differs (it shrinks as they go); u and v do not depend on it.
    let open = Ray { tfar: f32::INFINITY, ..*ray };
    let (u, v) = intersect_triangle(&open, p0, p1, p2).map_or(fallback, |(_, u, v)| (u, v));
    scene.cut_out(geom, prim, u, v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn is_valid_is_embrees_ray_valid() {
        let ok = Ray::new(Vec3::new(1.0, -2.0, 3.0), Vec3::new(0.0, 0.0, -1.0));
        assert!(ok.is_valid(), "an infinite tfar is allowed");
        assert!(Ray { org: Vec3::splat(RAY_LIMIT), dir: Vec3::splat(-RAY_LIMIT), ..ok }.is_valid());
        for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 1.9e18, -1.9e18] {
            for axis in 0..3 {
                let mut v = Vec3::ONE;
                v[axis] = bad;
                assert!(!Ray { org: v, ..ok }.is_valid(), "origin {v}");
                assert!(!Ray { dir: v, ..ok }.is_valid(), "direction {v}");
            }
        }
        assert!(!Ray { tnear: f32::NAN, ..ok }.is_valid());
        assert!(!Ray { tfar: f32::NAN, ..ok }.is_valid());
    }
}
