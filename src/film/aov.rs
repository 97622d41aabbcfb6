//! Arbitrary output variables (SPEC section 8): the layers `--aov` adds to an EXR beside R, G, B
//! and A, and the exact sums the first-hit ones are made of.
//!
//! The first-hit values of a sample ([`FirstHit`]: albedo ρd + ρs, world-space shading normal,
//! distance along the camera ray, position) add trunc(v · 2^64) per channel to i128 sums
//! ([`AovSum`]), the colour's rule ([`super::sums`]): any split of a pixel's samples into ranges,
//! threads, checkpoints or partial files gives the same integers. Albedo and normal are means over
//! all the pixel's samples; depth and position over the samples that hit (0 where none did).
//!
//! A camera ray that escapes has no surface: its normal is 0 (OIDN's convention for "no surface
//! here") and its albedo is the map's radiance it sees, clamped to [0, 1], so that the albedo
//! guide shows the background's edges where the colour image has them.

use glam::Vec3;

use super::sums::fixed_sum;
use super::{Film, PixelSum, Sums, SUM_BITS};
use crate::error::{Error, Result};
use crate::Rgb;

/// One AOV layer `--aov` may ask for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Aov {
    /// `albedo.R/G/B`: ρd + ρs at the first hit.
    Albedo,
    /// `normal.X/Y/Z`: the world-space shading normal at the first hit, towards the viewer.
    Normal,
    /// `depth.Z`: the distance along the camera ray to the first hit.
    Depth,
    /// `position.X/Y/Z`: the first hit's world-space position.
    Position,
    /// `variance.R/G/B`: the variance of the pixel's mean (what `--variance` writes).
    Variance,
    /// `spp.Y`: the samples the pixel took (what `--spp-map` writes).
    Spp,
}

impl Aov {
    /// Every AOV, in the order layers are listed.
    pub const ALL: [Aov; 6] = [Aov::Albedo, Aov::Normal, Aov::Depth, Aov::Position, Aov::Variance, Aov::Spp];

    /// The name `--aov` takes and the layer's prefix.
    pub fn name(self) -> &'static str {
        match self {
            Aov::Albedo => "albedo",
            Aov::Normal => "normal",
            Aov::Depth => "depth",
            Aov::Position => "position",
            Aov::Variance => "variance",
            Aov::Spp => "spp",
        }
    }

    /// The layer's channel names after its prefix.
    fn channels(self) -> &'static [&'static str] {
        match self {
            Aov::Albedo | Aov::Variance => &["R", "G", "B"],
            Aov::Normal | Aov::Position => &["X", "Y", "Z"],
            Aov::Depth => &["Z"],
            Aov::Spp => &["Y"],
        }
    }

    /// Whether the layer needs first-hit sums (the others derive from the colour's).
    fn first_hit(self) -> bool {
        matches!(self, Aov::Albedo | Aov::Normal | Aov::Depth | Aov::Position)
    }
}

/// A set of AOVs (what `--aov` asked for), listed in [`Aov::ALL`]'s order.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Aovs(u8);

impl Aovs {
    /// No AOV.
    pub const NONE: Aovs = Aovs(0);

    /// `--aov`'s comma list: any subset of the names, in any order; an unknown or empty name is
    /// an input error naming it and the valid ones.
    pub fn parse(list: &str) -> Result<Aovs> {
        let mut set = Aovs::NONE;
        for name in list.split(',').map(str::trim) {
            match Aov::ALL.iter().find(|a| a.name() == name) {
                Some(&a) => set.0 |= 1 << a as u8,
                None => {
                    let valid: Vec<&str> = Aov::ALL.iter().map(|a| a.name()).collect();
                    return Err(Error::input(format!(
                        "--aov: unknown layer '{name}'; the layers are {}",
                        valid.join(", ")
                    )));
                }
            }
        }
        Ok(set)
    }

    /// Whether `a` is in the set.
    pub fn has(self, a: Aov) -> bool {
        self.0 & (1 << a as u8) != 0
    }

    /// Whether the set is empty.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// The AOVs of the set, in [`Aov::ALL`]'s order.
    pub fn iter(self) -> impl Iterator<Item = Aov> {
        Aov::ALL.into_iter().filter(move |&a| self.has(a))
    }

    /// The names of the set, in order (as a partial's identity records them).
    pub fn names(self) -> Vec<&'static str> {
        self.iter().map(Aov::name).collect()
    }

    /// Whether the render must keep first-hit sums ([`AovSum`]) for this set.
    pub fn needs_sums(self) -> bool {
        self.iter().any(Aov::first_hit)
    }
}

/// What one sample's camera ray found first.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FirstHit {
    /// The camera ray hit a primitive (after alpha cut-outs).
    pub hit: bool,
    /// ρd + ρs there, textures applied; for an escape, the map's radiance clamped to [0, 1].
    pub albedo: Rgb,
    /// The world-space shading normal, towards the viewer; 0 for an escape.
    pub normal: Vec3,
    /// The distance along the camera ray (0 for an escape).
    pub depth: f32,
    /// The hit's position (0 for an escape).
    pub position: Vec3,
}

/// One pixel's exact first-hit sums: Σ trunc(v · 2^64) per channel.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct AovSum {
    /// Albedo, over all samples.
    pub albedo: [i128; 3],
    /// Shading normal, over all samples.
    pub normal: [i128; 3],
    /// Distance along the camera ray, over the samples that hit.
    pub depth: i128,
    /// Position, over the samples that hit.
    pub position: [i128; 3],
}

/// Values of an [`AovSum`] record, in its order (as a partial file stores them).
pub const AOV_VALUES: usize = 10;

impl AovSum {
    /// Adds one sample's first-hit values (saturating: never wraps).
    #[inline]
    pub fn add(&mut self, f: &FirstHit) {
        let add3 = |s: &mut [i128; 3], v: Vec3| {
            for c in 0..3 {
                s[c] = s[c].saturating_add(fixed_sum(v[c]));
            }
        };
        add3(&mut self.albedo, f.albedo);
        add3(&mut self.normal, f.normal);
        if f.hit {
            self.depth = self.depth.saturating_add(fixed_sum(f.depth));
            add3(&mut self.position, f.position);
        }
    }

    /// Adds another pixel's sums (samples of other indices).
    pub fn merge(&mut self, o: &AovSum) {
        for (a, b) in self.values_mut().into_iter().zip(o.values()) {
            *a = a.saturating_add(b);
        }
    }

    /// The ten sums in record order: albedo, normal, depth, position.
    pub fn values(&self) -> [i128; AOV_VALUES] {
        let (a, n, p) = (self.albedo, self.normal, self.position);
        [a[0], a[1], a[2], n[0], n[1], n[2], self.depth, p[0], p[1], p[2]]
    }

    /// The sums from [`AovSum::values`]' order.
    pub fn from_values(v: [i128; AOV_VALUES]) -> AovSum {
        AovSum { albedo: [v[0], v[1], v[2]], normal: [v[3], v[4], v[5]], depth: v[6], position: [v[7], v[8], v[9]] }
    }

    fn values_mut(&mut self) -> [&mut i128; AOV_VALUES] {
        let AovSum { albedo: [a0, a1, a2], normal: [n0, n1, n2], depth, position: [p0, p1, p2] } = self;
        [a0, a1, a2, n0, n1, n2, depth, p0, p1, p2]
    }
}

/// sum · 2^-64 / n as an f32 (0 when n is 0).
fn mean(sum: i128, n: u32) -> f32 {
    if n == 0 {
        return 0.0;
    }
    let v = sum as f64 / ((1u128 << SUM_BITS) as f64 * f64::from(n));
    v.clamp(-(f32::MAX as f64), f32::MAX as f64) as f32
}

/// One named channel of an EXR layer, row-major.
pub struct Channel {
    /// The full channel name, e.g. `albedo.R`.
    pub name: String,
    /// The values, row-major.
    pub values: Vec<f32>,
}

/// The alpha channel A of `sums`: per pixel, the fraction of its samples whose camera ray hit.
pub fn alpha(sums: &Sums) -> Vec<f32> {
    sums.pixels
        .iter()
        .map(|p| if p.count == 0 { 0.0 } else { (f64::from(p.hits) / f64::from(p.count)) as f32 })
        .collect()
}

/// The channels of the layers `aovs` asks for, from `sums` and its `film`; an error when a
/// first-hit layer is asked of sums that hold none.
pub fn layers(sums: &Sums, film: &Film, aovs: Aovs) -> Result<Vec<Channel>> {
    if aovs.needs_sums() && sums.aov.len() != sums.pixels.len() {
        return Err(Error::internal("first-hit AOVs asked of sums that hold none"));
    }
    let mut out = Vec::new();
    for a in aovs.iter() {
        for (c, ch) in a.channels().iter().enumerate() {
            let per_pixel = |i: usize, p: &PixelSum| -> f32 {
                let s = || sums.aov[i];
                match a {
                    Aov::Albedo => mean(s().albedo[c], p.count),
                    Aov::Normal => mean(s().normal[c], p.count),
                    Aov::Depth => mean(s().depth, p.hits),
                    Aov::Position => mean(s().position[c], p.hits),
                    Aov::Variance => film.variance[i][c],
                    Aov::Spp => p.count as f32,
                }
            };
            let values = sums.pixels.iter().enumerate().map(|(i, p)| per_pixel(i, p)).collect();
            out.push(Channel { name: format!("{}.{ch}", a.name()), values });
        }
    }
    Ok(out)
}

/// Writes the EXR of a render: R, G, B (the film's means), A, `noisy.R/G/B` when given (the
/// image before denoising), and the layers `aovs` asks for.
pub fn write_exr(
    path: &std::path::Path,
    sums: &Sums,
    film: &Film,
    noisy: Option<&[Rgb]>,
    aovs: Aovs,
    metadata: &super::Metadata,
) -> Result<()> {
    let mut channels = vec![Channel { name: "A".into(), values: alpha(sums) }];
    if let Some(noisy) = noisy {
        for (c, ch) in ["R", "G", "B"].iter().enumerate() {
            channels.push(Channel { name: format!("noisy.{ch}"), values: noisy.iter().map(|p| p[c]).collect() });
        }
    }
    channels.extend(layers(sums, film, aovs)?);
    super::output::write_exr_channels(path, film.width, film.height, &film.pixels, &channels, metadata)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_parse_in_any_order_and_unknown_names_are_named() {
        let a = Aovs::parse("spp,albedo,depth").expect("valid");
        assert_eq!(a.names(), ["albedo", "depth", "spp"]);
        assert!(a.needs_sums() && !Aovs::parse("variance,spp").expect("valid").needs_sums());
        let e = Aovs::parse("albedo,shadow").expect_err("unknown").to_string();
        assert!(e.contains("'shadow'") && e.contains("albedo, normal, depth, position, variance, spp"), "{e}");
        assert!(Aovs::parse("").is_err());
    }

    #[test]
    fn sums_merge_exactly_and_means_divide_by_hits() {
        let hit = FirstHit {
            hit: true,
            albedo: Rgb::new(0.5, 0.25, 0.125),
            normal: Vec3::Z,
            depth: 3.0,
            position: Vec3::new(1.0, -2.0, 0.1),
        };
        let miss = FirstHit { albedo: Rgb::ONE, ..FirstHit::default() };
        let mut whole = AovSum::default();
        [hit, miss, hit].iter().for_each(|f| whole.add(f));
        let (mut a, mut b) = (AovSum::default(), AovSum::default());
        a.add(&hit);
        b.add(&miss);
        b.add(&hit);
        a.merge(&b);
        assert_eq!(a, whole);
        assert_eq!(AovSum::from_values(whole.values()), whole);
        assert_eq!(mean(whole.depth, 2), 3.0);
        assert_eq!(mean(whole.albedo[0], 3), 2.0 / 3.0);
        assert_eq!(mean(whole.position[2], 2), 0.1);
    }
}
