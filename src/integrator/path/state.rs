//! The batch state of the path layer: the structure-of-arrays state of the paths in flight
//! ([`Live`]) and the per-bounce scratch ([`Scratch`]), kept per thread from batch to batch.

use glam::{Vec2, Vec3};

use crate::accel::{Hit, Ray};
use crate::env::{Draws, EnvSample, Lookups};
use crate::integrator::direct::{LeftFrom, LightSample, MapChoices};
use crate::integrator::shading::ShadingPoint;
use crate::light::Shares;
use crate::sampling::SampleState;
use crate::Rgb;

/// The state of the paths in flight, one entry per live path, in work-item order.
#[derive(Default)]
pub(super) struct Live {
    /// Index of the path's work item (and of its radiance in the output).
    pub(super) slot: Vec<u32>,
    /// Where the path stands in its pixel sample's sequence.
    pub(super) sample: Vec<SampleState>,
    /// The ray being traced.
    pub(super) ray: Vec<Ray>,
    /// Throughput β: the product of f·cos/pdf (and 1/survival) along the path.
    pub(super) beta: Vec<Rgb>,
    /// BRDF pdf of the direction `ray` was sampled in (for the MIS weight of an escape).
    pub(super) pdf: Vec<f32>,
    /// The closest hit of `ray`.
    pub(super) hit: Vec<Option<Hit>>,
    /// The shading point `ray` left (for the MIS weight of what the ray finds: the light
    /// choice there depends on it).
    pub(super) prev: Vec<LeftFrom>,
}

thread_local! {
    /// Each rendering thread's batch state, reused from call to call.
    pub(super) static BATCH: std::cell::RefCell<(Live, Scratch)> = std::cell::RefCell::default();
}

impl Live {
    pub(super) fn clear(&mut self) {
        self.truncate(0);
    }

    pub(super) fn len(&self) -> usize {
        self.slot.len()
    }

    /// Moves path `from` to position `to` ≤ `from` (compaction in place, order kept).
    #[inline]
    pub(super) fn keep(&mut self, from: usize, to: usize) {
        if from != to {
            self.slot[to] = self.slot[from];
            self.sample.swap(to, from);
            self.ray[to] = self.ray[from];
            self.beta[to] = self.beta[from];
            self.pdf[to] = self.pdf[from];
            self.hit[to] = self.hit[from];
            self.prev[to] = self.prev[from];
        }
    }

    /// Keeps the first `n` paths.
    pub(super) fn truncate(&mut self, n: usize) {
        self.slot.truncate(n);
        self.sample.truncate(n);
        self.ray.truncate(n);
        self.beta.truncate(n);
        self.pdf.truncate(n);
        self.hit.truncate(n);
        self.prev.truncate(n);
    }
}

/// Per-bounce values of the live paths, the batch's escapes and its shadow rays.
#[derive(Default)]
pub(super) struct Scratch {
    /// Escaped paths: slot, throughput, direction, BRDF pdf; their texels and what they add.
    pub(super) esc_slot: Vec<u32>,
    pub(super) esc_beta: Vec<Rgb>,
    pub(super) esc_dir: Vec<Vec3>,
    pub(super) esc_pdf: Vec<f32>,
    /// With scene lights: the map's share of the light samples at the hit each escape left.
    pub(super) esc_share: Vec<f32>,
    pub(super) lookups: Lookups,
    pub(super) looked: Vec<(Rgb, f32)>,
    /// The bounce's four sample dimensions: light sample (0, 1), BRDF sample (2, 3).
    pub(super) u: Vec<[f32; 4]>,
    /// The light samples' uniforms, and the texels drawn for them (scratch of the map's sampling).
    pub(super) light_u: Vec<Vec2>,
    /// The geometric normal of each light sample's hit: samples below it skip their look-ups.
    pub(super) normals: Vec<Vec3>,
    pub(super) draws: Draws,
    pub(super) light: Vec<Option<EnvSample>>,
    /// The light samples where the scene has lights of its own (instead of `light`).
    pub(super) scene_light: Vec<Option<LightSample>>,
    /// The light samples among those that chose the map, drawn together.
    pub(super) map_choices: MapChoices,
    /// With scene lights: the groups' shares at each shading point.
    pub(super) shares: Vec<Shares>,
    pub(super) shading: Vec<Option<ShadingPoint>>,
    /// Shadow rays towards light samples that can contribute, with the path's slot and the
    /// radiance it adds when the ray is not blocked.
    pub(super) shadow: Vec<Ray>,
    pub(super) shadow_slot: Vec<u32>,
    pub(super) shadow_radiance: Vec<Rgb>,
    pub(super) blocked: Vec<bool>,
    /// The candidates of `product`'s resampled light samples.
    pub(super) product: super::product::Candidates,
    /// The extra camera rays of pixels on an emitter's edge.
    pub(super) edge: super::seen::EdgeScratch,
}

/// Bytes of batch state per path in flight: the live paths' arrays and the per-bounce scratch.
pub const BYTES_PER_PATH: usize = std::mem::size_of::<u32>()
    + std::mem::size_of::<Rgb>()
    + std::mem::size_of::<Vec3>()
    + std::mem::size_of::<f32>()
    + std::mem::size_of::<f32>()
    + Lookups::BYTES_PER_ITEM
    + std::mem::size_of::<(Rgb, f32)>()
    + std::mem::size_of::<u32>()
    + std::mem::size_of::<SampleState>()
    + std::mem::size_of::<Ray>()
    + std::mem::size_of::<Rgb>()
    + std::mem::size_of::<f32>()
    + std::mem::size_of::<Option<Hit>>()
    + std::mem::size_of::<LeftFrom>()
    + std::mem::size_of::<Option<LightSample>>()
    + std::mem::size_of::<[f32; 4]>()
    + std::mem::size_of::<Vec2>()
    + std::mem::size_of::<Vec3>()
    + Draws::BYTES_PER_ITEM
    + std::mem::size_of::<Option<EnvSample>>()
    + std::mem::size_of::<Option<ShadingPoint>>()
    + std::mem::size_of::<Ray>()
    + std::mem::size_of::<u32>()
    + std::mem::size_of::<Rgb>()
    + std::mem::size_of::<bool>()
    // With scene lights, where the map's samples go, their shares and uniforms (the rest of
    // `MapChoices` stands in for the map-only buffers, then empty).
    + std::mem::size_of::<u32>()
    + std::mem::size_of::<f32>()
    + std::mem::size_of::<Vec2>()
    + std::mem::size_of::<Shares>()
    + super::seen::EDGE_BYTES_PER_PATH;
