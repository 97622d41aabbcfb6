//! What a render gives back: the image, the rays it traced, its time.

use crate::film::{Film, Sums};

/// Counts of traced rays by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RayCounts {
    /// Primary rays.
    pub camera: u64,
    /// Continuation rays.
    pub bounce: u64,
    /// Shadow rays towards environment samples.
    pub shadow: u64,
    /// Environment samples drawn beyond a hit's first (`--light-samples` above 1): not rays,
    /// but a cost that a count of rays alone would miss.
    pub extra_light: u64,
}

impl RayCounts {
    /// All rays.
    pub fn total(&self) -> u64 {
        self.camera + self.bounce + self.shadow
    }

    /// Adds `o`'s counts to these.
    pub fn add(&mut self, o: &RayCounts) {
        self.camera += o.camera;
        self.bounce += o.bounce;
        self.shadow += o.shadow;
        self.extra_light += o.extra_light;
    }
}

/// The result of a render.
#[derive(Clone, Debug)]
pub struct Rendered {
    /// The image.
    pub film: Film,
    /// Rays traced.
    pub rays: RayCounts,
    /// Wall-clock seconds spent rendering.
    pub seconds: f64,
    /// Samples whose radiance was not finite, or whose path made a ray no backend may trace
    /// ([`crate::accel::Ray::is_valid`]; the path ends there): counted as black; should be 0.
    pub invalid_samples: u64,
    /// True when env/mis fell back to BRDF sampling because the map has no distribution.
    pub fell_back: bool,
}

/// The result of a render under a [`super::Budget`]: the image and the samples per pixel it holds.
#[derive(Clone, Debug)]
pub struct Progressive {
    /// The image of `spp` samples per pixel.
    pub rendered: Rendered,
    /// Samples per pixel reached (the count itself under an spp budget).
    pub spp: u32,
}

/// Exact sums of a run of blocks and what it took to make them (a checkpoint's content).
#[derive(Clone, Debug)]
pub struct Accumulated {
    /// Per-pixel exact sums (those a run started from included).
    pub sums: Sums,
    /// The sample index after the last one rendered.
    pub next: u32,
    /// Rays traced by this run.
    pub rays: RayCounts,
    /// Samples of this run whose radiance was not finite or whose path made an invalid ray
    /// (counted as black; should be 0).
    pub invalid_samples: u64,
    /// Wall-clock seconds of this run.
    pub seconds: f64,
    /// True when the run stopped early because it was asked to ([`super::Flow::Stop`]).
    pub stopped: bool,
}

impl Accumulated {
    /// The image of the sums, as a [`Rendered`] (`fell_back`: see [`Rendered::fell_back`]).
    pub fn rendered(&self, fell_back: bool) -> Rendered {
        Rendered {
            film: self.sums.film(),
            rays: self.rays,
            seconds: self.seconds,
            invalid_samples: self.invalid_samples,
            fell_back,
        }
    }
}
