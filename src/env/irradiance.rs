//! An estimate of the irradiance a map sends onto a surface of normal n, for choosing between
//! the map and the scene's own lights at a shading point (`docs/methods/lights.md`): the map's
//! luminance projected onto the nine real spherical harmonics of bands 0–2 and convolved with the
//! clamped cosine (Ramamoorthi and Hanrahan 2001, "An efficient representation for irradiance
//! environment maps"). The convolution's higher bands are small (Â₃ = 0, Â₄ = π/24), so nine
//! numbers give the irradiance to a few per cent: plenty for a choice, which only has to be
//! positive wherever the map can light the point to stay unbiased ([`Irradiance::at`] has a floor).

use glam::{Vec2, Vec3};

use super::Environment;
use crate::luminance;
use crate::sampling::radical_inverse::radical_inverse;

/// Light samples of the map that the projection averages (Hammersley points through the map's
/// own luminance distribution, so a small sun is found as reliably as the sky).
const SAMPLES: u32 = 4096;

/// Share of the map's mean irradiance (∫Y dω / 4, what a uniform map of the same power gives)
/// below which [`Irradiance::at`] does not go: band-limited, the projection can dip to zero or
/// below where the true irradiance is small but positive.
const FLOOR: f32 = 0.05;

/// The cosine-convolved band-0–2 projection of a map's luminance: E(n) = Σₖ cₖ·bₖ(n) with
/// b = (1, y, z, x, xy, yz, 3z² − 1, xz, x² − y²) and cₖ = Â_l·(SH constant)²·L_lm.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Irradiance {
    c: [f32; 9],
    floor: f32,
}

/// The polynomial part bₖ(n) of the nine real spherical harmonics.
#[inline]
fn basis(n: Vec3) -> [f32; 9] {
    let (x, y, z) = (n.x, n.y, n.z);
    [1.0, y, z, x, x * y, y * z, 3.0 * z * z - 1.0, x * z, x * x - y * y]
}

/// The squares of the real spherical harmonics' normalising constants (Y_lm = kₖ·bₖ) times the
/// clamped cosine's convolution factors Â₀ = π, Â₁ = 2π/3, Â₂ = π/4.
const WEIGHTS: [f32; 9] = {
    const PI: f32 = std::f32::consts::PI;
    let k0 = 0.282_094_8_f32 * 0.282_094_8;
    let k1 = 0.488_602_5_f32 * 0.488_602_5;
    let k2 = 1.092_548_4_f32 * 1.092_548_4;
    let k20 = 0.315_391_57_f32 * 0.315_391_57;
    let k22 = 0.546_274_2_f32 * 0.546_274_2;
    let (a0, a1, a2) = (PI, 2.0 * PI / 3.0, PI / 4.0);
    [a0 * k0, a1 * k1, a1 * k1, a1 * k1, a2 * k2, a2 * k2, a2 * k20, a2 * k2, a2 * k22]
};

impl Irradiance {
    /// The estimate for `env` (its luminance distribution), None where it has none (black).
    pub fn of(env: &Environment) -> Option<Self> {
        if !env.has_distribution() {
            return None;
        }
        // L_lm/k = (1/N) Σ Y(ωᵢ)·bₖ(ωᵢ)/pdf(ωᵢ), in f64: the sum of 4096 terms.
        let mut acc = [0.0f64; 9];
        let mut used = 0u32;
        for i in 0..SAMPLES {
            let u = Vec2::new((i as f32 + 0.5) / SAMPLES as f32, radical_inverse(2, i as u64));
            let Some(s) = env.sample(u) else { continue };
            let w = luminance(s.radiance) as f64 / s.pdf as f64;
            if !w.is_finite() {
                continue;
            }
            used += 1;
            for (a, b) in acc.iter_mut().zip(basis(s.dir)) {
                *a += w * b as f64;
            }
        }
        if used == 0 {
            return None;
        }
        let c = std::array::from_fn(|k| (acc[k] / SAMPLES as f64) as f32 * WEIGHTS[k]);
        let floor = FLOOR * (env.luminance_integral() / 4.0) as f32;
        Some(Irradiance { c, floor })
    }

    /// The estimated irradiance (luminance) onto a surface of unit normal `n`, at least the
    /// floor (a share of the map's mean irradiance), so that it is positive for every normal.
    #[inline]
    pub fn at(&self, n: Vec3) -> f32 {
        let b = basis(n);
        let e: f32 = self.c.iter().zip(b).map(|(c, b)| c * b).sum();
        // NaN (a zero normal is not one) falls to the floor too.
        if e > self.floor {
            e
        } else {
            self.floor
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::Mapping;
    use crate::Rgb;

    /// The clamped-cosine irradiance of `env` at normal `n` by quadrature over a fine lat-long
    /// grid of directions (midpoints in φ and cos θ, equal solid angle per cell).
    fn brute_force(env: &Environment, n: Vec3) -> f64 {
        let (w, h) = (512, 256);
        let mut sum = 0.0f64;
        for j in 0..h {
            let z = 1.0 - 2.0 * (j as f64 + 0.5) / h as f64;
            let s = (1.0 - z * z).max(0.0).sqrt();
            for i in 0..w {
                let phi = 2.0 * std::f64::consts::PI * (i as f64 + 0.5) / w as f64;
                let d = Vec3::new((s * phi.cos()) as f32, z as f32, (s * phi.sin()) as f32);
                let c = d.dot(n).max(0.0) as f64;
                if c > 0.0 {
                    sum += luminance(env.radiance(d)) as f64 * c;
                }
            }
        }
        sum * 4.0 * std::f64::consts::PI / (w * h) as f64
    }

    #[test]
    fn a_uniform_map_gives_pi_times_its_radiance_for_every_normal() {
        let env = Environment::uniform(Rgb::splat(2.0));
        let e = Irradiance::of(&env).expect("lit");
        for n in [Vec3::Y, -Vec3::Y, Vec3::X, Vec3::new(1.0, 1.0, 1.0).normalize()] {
            let got = e.at(n);
            assert!((got / (2.0 * std::f32::consts::PI) - 1.0).abs() < 2e-3, "{n}: {got}");
        }
    }

    #[test]
    fn a_sky_with_a_sun_matches_quadrature_within_the_bands_error() {
        // A dim sky and a bright patch 30° from the zenith: the hard case for nine numbers.
        let (w, h) = (64, 32);
        let mut px = vec![Rgb::splat(0.2); w * h];
        for y in 5..8 {
            for x in 10..13 {
                px[y * w + x] = Rgb::splat(400.0);
            }
        }
        let env = Environment::from_texels(w, h, px, Mapping::LatLong, 1.0, 0.0).expect("map");
        let e = Irradiance::of(&env).expect("lit");
        let mean = env.luminance_integral() / 4.0;
        for n in [Vec3::Y, -Vec3::Y, Vec3::X, -Vec3::X, Vec3::Z, Vec3::new(0.3, 0.8, -0.5).normalize()] {
            let want = brute_force(&env, n);
            let got = e.at(n) as f64;
            // Bands 0–2 of the clamped cosine miss at most about 10 % of the mean irradiance.
            assert!((got - want).abs() < 0.1 * mean + 0.05 * want, "{n}: {got} against {want}");
            assert!(got > 0.0);
        }
    }

    #[test]
    fn a_black_map_has_no_estimate() {
        let env = Environment::uniform(Rgb::ZERO);
        assert!(Irradiance::of(&env).is_none());
    }
}
