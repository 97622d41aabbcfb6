//! The light the camera sees directly, from more camera rays where a pixel sees an emitter's
//! edge (`--edge-rays K`).
//!
//! Where an emitter's outline crosses a pixel, whether a camera ray lands on the emitter is a
//! coin flip worth the emitter's whole radiance: in the Cornell box, the 1 % of pixels on the
//! ceiling light's edge held half of the image's squared error at 64 spp. There, each path
//! estimates the light its camera ray sees (the emission of the first hit, the map where it
//! escapes) as the mean over K camera rays: its own, which the path goes on from, and K − 1
//! more through points of a stratified set of its own per pixel (spp·(K − 1) points). The
//! extra rays cost one closest hit each and no shading.
//!
//! Which pixels get them is decided by five probe rays per pixel (its four corners and its
//! centre): the pixel gets K rays per path when one probe sees over twice the emitted radiance
//! of another, in some channel. A
//! straight edge across a pixel separates its corners, so probes find the edges of every
//! emitter larger than a pixel. The estimator is unbiased whatever the probes decide, since
//! each pixel's K is fixed before its samples are drawn; a missed edge keeps its noise.

use super::{traceable, Paths, WorkItem};
use crate::accel::{Hit, Ray};
use crate::integrator::rendered::RayCounts;
use crate::sampling::Sequence;
use crate::Rgb;
use std::sync::atomic::{AtomicU8, Ordering};

/// Salt of the extra rays' sequence seed, apart from the paths' own.
const EDGE_SEED_SALT: u64 = 0x4564_6765_5261_7973;

/// Probe points of a pixel, as offsets from its corner: the four corners and the centre.
const PROBES: [(f32, f32); 5] = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (0.5, 0.5)];

/// The extra camera rays of pixels on an emitter's edge.
pub(super) struct EdgeRays {
    /// Camera rays per path in such a pixel (K ≥ 2).
    k: u32,
    /// Where the K − 1 extra rays of sample i go: its indices (K − 1)·i .. (K − 1)·(i + 1).
    seq: Sequence,
    /// Each pixel's probe verdict once known (0: not yet probed, 1: no edge, 2: an edge): a
    /// pixel's samples come in several batches, and the verdict is a function of the pixel alone.
    verdicts: Vec<AtomicU8>,
}

impl EdgeRays {
    /// K rays per path for a `pixels`-pixel render whose paths draw from `paths_seq`; None for
    /// K ≤ 1.
    pub(super) fn new(k: u32, paths_seq: &Sequence, seed: u64, scramble: bool, pixels: usize) -> Option<Self> {
        (k > 1).then(|| {
            let spp = paths_seq.spp().saturating_mul(k - 1);
            EdgeRays {
                k,
                seq: Sequence::new(paths_seq.kind(), seed ^ EDGE_SEED_SALT, spp, scramble),
                verdicts: (0..pixels).map(|_| AtomicU8::new(0)).collect(),
            }
        })
    }
}

/// The extra rays waiting to be traced, with the work item each adds to.
#[derive(Default)]
pub(super) struct EdgeScratch {
    /// Each item's weight of what its own camera ray sees directly: 1/K on an edge, else 1.
    pub(super) own: Vec<f32>,
    rays: Vec<Ray>,
    slot: Vec<u32>,
    hits: Vec<Option<Hit>>,
    dirs: Vec<glam::Vec3>,
    esc_slot: Vec<u32>,
    lookups: crate::env::Lookups,
    looked: Vec<(Rgb, f32)>,
}

/// Bytes per path in flight of [`EdgeScratch`]: the weight, and at most one pending extra ray
/// (with its slot, hit and escape) per item, as they are traced in rounds of the batch's size.
pub(super) const EDGE_BYTES_PER_PATH: usize = std::mem::size_of::<f32>()
    + std::mem::size_of::<Ray>()
    + 2 * std::mem::size_of::<u32>()
    + std::mem::size_of::<Option<Hit>>()
    + std::mem::size_of::<glam::Vec3>()
    + crate::env::Lookups::BYTES_PER_ITEM
    + std::mem::size_of::<(Rgb, f32)>();

impl Paths<'_> {
    /// For every item of a pixel on an emitter's edge: the weight 1/K of its own camera ray's
    /// direct light into `es.own`, and the light of its K − 1 extra rays, each weighted 1/K,
    /// added to `out` (NaN where one cannot be traced). `es.own` is left empty without edge rays.
    pub(super) fn edge_rays(&self, items: &[WorkItem], es: &mut EdgeScratch, out: &mut [Rgb], rays: &mut RayCounts) {
        es.own.clear();
        let Some(edge) = &self.edge else { return };
        es.own.resize(items.len(), 1.0);
        let s = &self.settings;
        let w = 1.0 / edge.k as f32;
        let cap = items.len().max(64);
        es.rays.clear();
        es.slot.clear();
        let mut start = 0;
        while start < items.len() {
            let (x, y) = (items[start].x, items[start].y);
            let end = start + items[start..].iter().take_while(|it| (it.x, it.y) == (x, y)).count();
            let pixel = y * s.width + x;
            let verdict = edge.verdicts.get(pixel as usize).map_or(1, |v| v.load(Ordering::Relaxed));
            let on_edge = match verdict {
                0 => {
                    rays.camera += PROBES.len() as u64;
                    let on = self.on_edge(x, y);
                    // Threads that race here store the same verdict.
                    edge.verdicts[pixel as usize].store(if on { 2 } else { 1 }, Ordering::Relaxed);
                    on
                }
                v => v == 2,
            };
            if on_edge {
                for (i, item) in items.iter().enumerate().take(end).skip(start) {
                    es.own[i] = w;
                    let first = item.sample.saturating_mul(edge.k - 1);
                    for j in 0..edge.k - 1 {
                        let mut state = edge.seq.start(pixel, first.saturating_add(j));
                        let u = edge.seq.next_4d(&mut state);
                        let (org, dir) =
                            s.camera.ray_with(self.half_tan, x as f32 + u[0], y as f32 + u[1], s.width, s.height);
                        let ray = Ray::new(org, dir);
                        if !traceable(&ray) {
                            out[i] = Rgb::NAN;
                            continue;
                        }
                        es.rays.push(ray);
                        es.slot.push(i as u32);
                        if es.rays.len() >= cap {
                            self.seen_light(es, w, out, rays);
                        }
                    }
                }
            }
            start = end;
        }
        self.seen_light(es, w, out, rays);
    }

    /// Whether the probes of pixel (`x`, `y`) see an emitter's edge: in some channel, one sees
    /// more than twice the emitted radiance of another (an emitter against a non-emitter
    /// always; a textured emitter's gentle gradients, which extra rays would gain little on, not).
    fn on_edge(&self, x: u32, y: u32) -> bool {
        let s = &self.settings;
        let (mut lo, mut hi) = (Rgb::splat(f32::INFINITY), Rgb::ZERO);
        for (dx, dy) in PROBES {
            let (org, dir) = s.camera.ray_with(self.half_tan, x as f32 + dx, y as f32 + dy, s.width, s.height);
            let ray = Ray::new(org, dir);
            if !traceable(&ray) {
                return false;
            }
            let le = self.accel.intersect(&ray).map_or(Rgb::ZERO, |h| self.surfaces.emission_seen(&h, dir));
            lo = lo.min(le);
            hi = hi.max(le);
        }
        hi.cmpgt(lo * 2.0).any()
    }

    /// Traces the pending extra rays and adds w × what each sees (front-face emission, or the
    /// map's radiance unless `--transparent`) to its item; the pending list is emptied.
    fn seen_light(&self, es: &mut EdgeScratch, w: f32, out: &mut [Rgb], rays: &mut RayCounts) {
        if es.rays.is_empty() {
            return;
        }
        rays.camera += es.rays.len() as u64;
        es.hits.clear();
        es.hits.resize(es.rays.len(), None);
        self.accel.intersect_batch(&es.rays, &mut es.hits);
        es.dirs.clear();
        es.esc_slot.clear();
        for ((ray, hit), &slot) in es.rays.iter().zip(&es.hits).zip(&es.slot) {
            match hit {
                Some(h) => {
                    let le = self.surfaces.emission_seen(h, ray.dir);
                    if le != Rgb::ZERO {
                        out[slot as usize] += le * w;
                    }
                }
                None => {
                    es.dirs.push(ray.dir);
                    es.esc_slot.push(slot);
                }
            }
        }
        es.rays.clear();
        es.slot.clear();
        if es.dirs.is_empty() || self.settings.transparent {
            return;
        }
        // A camera ray sees the map with weight 1, as `Gathering::on_escapes` gives it.
        self.env.radiance_pdf_many(None, &es.dirs, &mut es.lookups, &mut es.looked);
        for (&slot, &(le, _)) in es.esc_slot.iter().zip(es.looked.iter()) {
            out[slot as usize] += le * w;
        }
    }
}
