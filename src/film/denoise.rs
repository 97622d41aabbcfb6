//! Denoising a finished image with Intel Open Image Denoise 2 (cargo feature `denoise`).
//!
//! The RT filter runs on the CPU device (the same bits on every machine, whatever GPU it has),
//! with HDR input and the albedo and normal guides marked clean: they are exact means of many
//! samples, which OIDN's `cleanAux` mode expects for final frames (it then keeps their detail
//! instead of denoising them too). Without the feature, [`denoise`] is the input error the CLI
//! exits 2 on.

use super::aov::Aovs;
use crate::error::{Error, Result};
use crate::Rgb;

/// Whether this build can denoise (built with the cargo feature `denoise`).
pub fn available() -> bool {
    cfg!(feature = "denoise")
}

/// The Open Image Denoise version this build was linked against ("2.5.1"), when it has the
/// feature and the library's file name told the build script.
pub fn version() -> Option<&'static str> {
    option_env!("EMBRACE_OIDN_VERSION")
}

/// Ok when this build can denoise, else the input error naming the feature and how to get it.
pub fn require() -> Result<()> {
    if available() {
        Ok(())
    } else {
        Err(missing())
    }
}

fn missing() -> Error {
    Error::input(
        "--denoise needs embrace built with the cargo feature `denoise` (cargo build --release --features denoise; \
         scripts/setup.sh fetches Intel Open Image Denoise)",
    )
}

/// The denoised `film`, guided by the mean albedo and normal of `sums`' first-hit sums (its
/// variance stays the noisy mean's); an internal error when the sums hold none (callers check
/// [`has_guides`] first, to name the file that lacks them).
pub fn denoise_film(sums: &super::Sums, film: &super::Film) -> Result<super::Film> {
    if !has_guides(sums) {
        return Err(Error::internal("denoise: the sums hold no albedo and normal sums"));
    }
    let guides = super::aov::layers(sums, film, Aovs::parse("albedo,normal")?)?;
    let rgb = |k: usize| -> Vec<Rgb> {
        let c = &guides[3 * k..3 * k + 3];
        (0..film.pixels.len()).map(|i| Rgb::new(c[0].values[i], c[1].values[i], c[2].values[i])).collect()
    };
    let pixels = denoise(film.width, film.height, &film.pixels, &rgb(0), &rgb(1))?;
    Ok(super::Film { pixels, ..film.clone() })
}

/// Whether `sums` hold the first-hit sums the guides are made of.
pub fn has_guides(sums: &super::Sums) -> bool {
    !sums.pixels.is_empty() && sums.aov.len() == sums.pixels.len()
}

/// Checks that the three row-major buffers hold `width × height` finite pixels.
#[cfg(feature = "denoise")]
fn check(width: u32, height: u32, color: &[Rgb], albedo: &[Rgb], normal: &[Rgb]) -> Result<()> {
    let n = width as usize * height as usize;
    if n == 0 {
        return Err(Error::input(format!("denoise: the image is {width}×{height}; it needs at least one pixel")));
    }
    for (name, buf) in [("color", color), ("albedo", albedo), ("normal", normal)] {
        if buf.len() != n {
            return Err(Error::input(format!(
                "denoise: the {name} image has {} pixels, not {width}×{height} = {n}",
                buf.len()
            )));
        }
        if let Some(i) = buf.iter().position(|p| !p.is_finite()) {
            let (x, y) = (i % width as usize, i / width as usize);
            return Err(Error::input(format!(
                "denoise: the {name} image has a non-finite value {} at pixel ({x}, {y})",
                buf[i]
            )));
        }
    }
    Ok(())
}

/// The denoised `color` (row-major, `width × height`), guided by the pixels' mean `albedo` (in
/// [0, 1]) and mean shading `normal` (any length, world or camera space).
///
/// Mismatched sizes and non-finite inputs are input errors; a failure inside OIDN is an internal
/// error with OIDN's message.
#[cfg(feature = "denoise")]
pub fn denoise(width: u32, height: u32, color: &[Rgb], albedo: &[Rgb], normal: &[Rgb]) -> Result<Vec<Rgb>> {
    check(width, height, color, albedo, normal)?;
    let oidn_error = |what: &str, e: oidn::Error| Error::internal(format!("Open Image Denoise: {what}: {e}"));
    let flat = |buf: &[Rgb]| buf.iter().flat_map(|p| p.to_array()).collect::<Vec<f32>>();
    let device = oidn::Device::cpu().map_err(|e| oidn_error("no CPU device", e))?;
    let albedo = device.create_buffer(&flat(albedo)).map_err(|e| oidn_error("albedo buffer", e))?;
    let normal = device.create_buffer(&flat(normal)).map_err(|e| oidn_error("normal buffer", e))?;
    let mut filter = oidn::RayTracing::try_new(&device).map_err(|e| oidn_error("RT filter", e))?;
    filter
        .image_dimensions(width as usize, height as usize)
        .hdr(true)
        .srgb(false)
        .clean_aux(true)
        .albedo_normal_buffer(albedo, normal)
        .map_err(|e| oidn_error("guides", e))?;
    let mut out = vec![0.0f32; 3 * color.len()];
    filter.filter(&flat(color), &mut out).map_err(|e| oidn_error("filtering", e))?;
    let out: Vec<Rgb> = out.chunks_exact(3).map(Rgb::from_slice).collect();
    // OIDN promises finite output for finite input; a broken library must not write NaN files.
    if out.iter().any(|p| !p.is_finite()) {
        return Err(Error::internal("Open Image Denoise returned non-finite pixels"));
    }
    Ok(out)
}

/// Without the feature: always the input error of [`require`].
#[cfg(not(feature = "denoise"))]
pub fn denoise(_width: u32, _height: u32, _color: &[Rgb], _albedo: &[Rgb], _normal: &[Rgb]) -> Result<Vec<Rgb>> {
    Err(missing())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(not(feature = "denoise"))]
    #[test]
    fn without_the_feature_denoising_is_exit_2_naming_it() {
        assert!(!available());
        assert_eq!(version(), None);
        let err = require().unwrap_err();
        assert_eq!(err.exit_code(), 2);
        assert!(err.to_string().contains("--features denoise"), "{err}");
        let px = [Rgb::ONE];
        let err = denoise(1, 1, &px, &px, &px).unwrap_err();
        assert_eq!(err.exit_code(), 2, "{err}");
    }

    #[cfg(feature = "denoise")]
    mod with_oidn {
        use super::*;
        use rand_core::{RngCore, SeedableRng};

        const W: u32 = 64;
        const H: u32 = 48;

        /// A smooth HDR gradient (values from 0.2 to 2.2).
        fn clean() -> Vec<Rgb> {
            (0..W * H)
                .map(|i| {
                    let (x, y) = ((i % W) as f32 / W as f32, (i / W) as f32 / H as f32);
                    Rgb::new(0.2 + 2.0 * x, 0.2 + 1.5 * y, 0.2 + x * y)
                })
                .collect()
        }

        fn mse(a: &[Rgb], b: &[Rgb]) -> f64 {
            a.iter().zip(b).map(|(p, q)| (*p - *q).length_squared() as f64).sum::<f64>() / a.len() as f64
        }

        #[test]
        fn denoising_a_noisy_gradient_lowers_its_error_at_least_5x() {
            assert!(available());
            assert!(version().is_some_and(|v| v.starts_with("2.")), "{:?}", version());
            let clean = clean();
            // Uniform noise of standard deviation 0.3 per channel, zero mean: Monte Carlo-like
            // noise around the true value.
            let mut rng = rand_pcg::Pcg32::seed_from_u64(28);
            let mut u = || (rng.next_u32() as f32 / u32::MAX as f32 - 0.5) * 0.3 * 12f32.sqrt();
            let noisy: Vec<Rgb> = clean.iter().map(|c| *c + Rgb::new(u(), u(), u())).collect();
            let albedo = vec![Rgb::splat(0.5); clean.len()];
            let normal = vec![Rgb::Z; clean.len()];
            let out = denoise(W, H, &noisy, &albedo, &normal).unwrap();
            assert_eq!(out.len(), clean.len());
            assert!(out.iter().all(|p| p.is_finite()));
            let (before, after) = (mse(&noisy, &clean), mse(&out, &clean));
            assert!((before - 0.27).abs() < 0.02, "the noise is not what the test assumes: MSE {before}");
            assert!(after * 5.0 < before, "MSE {before} before, {after} after denoising");
        }

        #[test]
        fn bad_sizes_and_non_finite_pixels_are_input_errors() {
            let px = vec![Rgb::ONE; (W * H) as usize];
            let short = &px[1..];
            for (c, a, n, what) in [
                (short, &px[..], &px[..], "color image has 3071 pixels"),
                (&px[..], short, &px[..], "albedo image has 3071 pixels"),
                (&px[..], &px[..], short, "normal image has 3071 pixels"),
            ] {
                let err = denoise(W, H, c, a, n).unwrap_err();
                assert_eq!(err.exit_code(), 2, "{err}");
                assert!(err.to_string().contains(what), "{err}");
            }
            let err = denoise(0, H, &[], &[], &[]).unwrap_err();
            assert!(err.to_string().contains("at least one pixel"), "{err}");
            let mut nan = px.clone();
            nan[(2 * W + 5) as usize].y = f32::NAN;
            let err = denoise(W, H, &px, &px, &nan).unwrap_err();
            assert_eq!(err.exit_code(), 2, "{err}");
            assert!(err.to_string().contains("normal image has a non-finite value"), "{err}");
            assert!(err.to_string().contains("pixel (5, 2)"), "{err}");
            nan[0].x = f32::INFINITY;
            let err = denoise(W, H, &nan, &px, &px).unwrap_err();
            assert!(err.to_string().contains("color image has a non-finite value"), "{err}");
        }
    }
}
