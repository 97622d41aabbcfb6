//! The display transform of every 8-bit colour output (SPEC section 8): exposure, a tone curve,
//! the sRGB transfer function, 8-bit codes. Linear outputs (EXR, RGBE, PFM) never pass through it.

use clap::{Args, ValueEnum};

use crate::Rgb;

/// The tone curve that maps linear radiance (after exposure) into the display's [0, 1].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, ValueEnum)]
pub enum Tonemap {
    /// min(max(x, 0), 1): exact below 1, highlights clip.
    Clamp,
    /// Narkowicz's fit of ACES, x(2.51x + 0.03) / (x(2.43x + 0.59) + 0.14), clipped to [0, 1].
    Aces,
    /// AgX as three.js's `AgXToneMapping` computes it: highlights roll off and desaturate.
    #[default]
    Agx,
}

impl std::fmt::Display for Tonemap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Tonemap::Clamp => "clamp",
            Tonemap::Aces => "aces",
            Tonemap::Agx => "agx",
        })
    }
}

/// The `--exposure` and `--tonemap` flags of the commands that write 8-bit colour images.
#[derive(Args, Debug, Clone, Copy, PartialEq)]
pub struct DisplayOptions {
    /// Exposure of the 8-bit colour outputs (.png) in stops: linear values are multiplied by
    /// 2^EV before the tone curve. Linear outputs (.exr, .hdr, .pfm) are never scaled.
    #[arg(long, value_name = "EV", default_value_t = 0.0, allow_hyphen_values = true, value_parser = parse_exposure)]
    pub exposure: f32,
    /// Tone curve of the 8-bit colour outputs (.png), applied after --exposure and before the
    /// sRGB transfer function: clamp clips at 1, aces is Narkowicz's ACES fit, agx is AgX as
    /// three.js implements it. Linear outputs are never tone-mapped.
    #[arg(long, value_enum, default_value_t = Tonemap::Agx)]
    pub tonemap: Tonemap,
}

impl Default for DisplayOptions {
    fn default() -> Self {
        DisplayOptions { exposure: 0.0, tonemap: Tonemap::Agx }
    }
}

/// `--exposure`'s parser: any finite number of stops (NaN or infinity would blacken or blow out
/// every pixel).
fn parse_exposure(text: &str) -> std::result::Result<f32, String> {
    match text.trim().parse::<f32>() {
        Ok(ev) if ev.is_finite() => Ok(ev),
        _ => Err(format!("need a finite number of stops (e.g. -1, 0, 1.5), not {text:?}")),
    }
}

impl DisplayOptions {
    /// Linear RGB → 8-bit sRGB codes: srgb8(tonemap(2^exposure · c)) per channel (AgX mixes them).
    pub fn encode(&self, c: Rgb) -> [u8; 3] {
        let t = self.tonemap.apply(c * self.exposure.exp2());
        [srgb8(t.x), srgb8(t.y), srgb8(t.z)]
    }
}

impl Tonemap {
    /// The curve applied to a linear colour; the result lies in [0, 1] (NaN counts as 0).
    pub fn apply(self, c: Rgb) -> Rgb {
        let c = Rgb::new(finite_or_zero(c.x), finite_or_zero(c.y), finite_or_zero(c.z));
        match self {
            Tonemap::Clamp => Rgb::new(clamp(c.x), clamp(c.y), clamp(c.z)),
            Tonemap::Aces => Rgb::new(aces(c.x), aces(c.y), aces(c.z)),
            Tonemap::Agx => agx(c),
        }
    }
}

/// NaN → 0; ±∞ stay (every curve saturates at +∞ and gives 0 at −∞).
fn finite_or_zero(x: f32) -> f32 {
    if x.is_nan() {
        0.0
    } else {
        x
    }
}

/// clamp(x) = min(max(x, 0), 1).
fn clamp(x: f32) -> f32 {
    x.clamp(0.0, 1.0)
}

/// aces(x) = x(2.51x + 0.03) / (x(2.43x + 0.59) + 0.14) for x ≥ 0, clipped to [0, 1].
fn aces(x: f32) -> f32 {
    if x == f32::INFINITY {
        return 1.0;
    }
    let x = x.max(0.0);
    ((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14)).clamp(0.0, 1.0)
}

/// A 3×3 matrix by rows (three.js writes its `mat3`s by columns: these are their transposes).
type Mat3 = [[f32; 3]; 3];

fn mul(m: &Mat3, v: [f32; 3]) -> [f32; 3] {
    m.map(|r| r[0] * v[0] + r[1] * v[1] + r[2] * v[2])
}

/// Linear Rec.709/sRGB primaries → linear Rec.2020 (ITU-R BT.2407, as three.js rounds it).
const SRGB_TO_REC2020: Mat3 = [[0.6274, 0.3293, 0.0433], [0.0691, 0.9195, 0.0113], [0.0164, 0.0880, 0.8956]];
/// Linear Rec.2020 → linear Rec.709/sRGB (BT.2407).
const REC2020_TO_SRGB: Mat3 = [[1.6605, -0.5876, -0.0728], [-0.1246, 1.1329, -0.0083], [-0.0182, -0.1006, 1.1187]];
/// AgX's inset: pulls the primaries towards white so that bright saturated colours desaturate.
#[allow(clippy::excessive_precision)]
const AGX_INSET: Mat3 = [
    [0.856627153315983, 0.0951212405381588, 0.0482516061458583],
    [0.137318972929847, 0.761241990602591, 0.101439036467562],
    [0.11189821299995, 0.0767994186031903, 0.811302368396859],
];
/// AgX's outset (three.js's explicit inverse of Filament's `AgXOutsetMatrixInv`).
#[allow(clippy::excessive_precision)]
const AGX_OUTSET: Mat3 = [
    [1.1271005818144368, -0.11060664309660323, -0.016493938717834573],
    [-0.1413297634984383, 1.157823702216272, -0.016493938717834257],
    [-0.14132976349843826, -0.11060664309660294, 1.2519364065950405],
];
/// The log2 encoding's range: log2(2^−10 · 0.18) and log2(2^6.5 · 0.18), stops around mid grey.
const AGX_MIN_EV: f32 = -12.47393;
/// See [`AGX_MIN_EV`].
const AGX_MAX_EV: f32 = 4.026069;

/// AgX's sigmoid on the log-encoded [0, 1]: 15.5x⁶ − 40.14x⁵ + 31.96x⁴ − 6.868x³ + 0.4298x² + 0.1191x − 0.00232.
fn agx_contrast(x: f32) -> f32 {
    let (x2, x4) = (x * x, x * x * x * x);
    15.5 * x4 * x2 - 40.14 * x4 * x + 31.96 * x4 - 6.868 * x2 * x + 0.4298 * x2 + 0.1191 * x - 0.00232
}

/// agx(c) = clamp(R2020→709 · max(outset · σ(clamp((log2(max(inset · R709→2020 · c, 1e−10)) − min) / (max − min))), 0)^2.2).
fn agx(c: Rgb) -> Rgb {
    let v = mul(&AGX_INSET, mul(&SRGB_TO_REC2020, [c.x, c.y, c.z]));
    let v = v.map(|x| agx_contrast(((x.max(1e-10).log2() - AGX_MIN_EV) / (AGX_MAX_EV - AGX_MIN_EV)).clamp(0.0, 1.0)));
    let v = mul(&REC2020_TO_SRGB, mul(&AGX_OUTSET, v).map(|x| x.max(0.0).powf(2.2)));
    Rgb::new(clamp(v[0]), clamp(v[1]), clamp(v[2]))
}

/// Encodes a linear value as an 8-bit sRGB code, clamping to [0, 1] (NaN → 0):
/// round(255 · (12.92 c if c ≤ 0.0031308, else 1.055 c^(1/2.4) − 0.055)).
pub fn srgb8(linear: f32) -> u8 {
    let c = if linear.is_nan() { 0.0 } else { linear.clamp(0.0, 1.0) };
    let s = if c <= 0.003_130_8 { 12.92 * c } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 };
    (s * 255.0 + 0.5) as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    /// three.js's AgX in f64, its matrices copied as three.js writes them (GLSL `mat3`s of
    /// columns, so M·v = c₀v₀ + c₁v₁ + c₂v₂): independent of the row layout above.
    fn agx_reference(v: [f64; 3]) -> [f64; 3] {
        type Cols = [[f64; 3]; 3];
        let by_cols = |m: &Cols, v: [f64; 3]| -> [f64; 3] {
            std::array::from_fn(|i| m[0][i] * v[0] + m[1][i] * v[1] + m[2][i] * v[2])
        };
        let rec2020_to_srgb: Cols =
            [[1.6605, -0.1246, -0.0182], [-0.5876, 1.1329, -0.1006], [-0.0728, -0.0083, 1.1187]];
        let srgb_to_rec2020: Cols = [[0.6274, 0.0691, 0.0164], [0.3293, 0.9195, 0.0880], [0.0433, 0.0113, 0.8956]];
        let inset: Cols = [
            [0.856627153315983, 0.137318972929847, 0.11189821299995],
            [0.0951212405381588, 0.761241990602591, 0.0767994186031903],
            [0.0482516061458583, 0.101439036467562, 0.811302368396859],
        ];
        let outset: Cols = [
            [1.1271005818144368, -0.1413297634984383, -0.14132976349843826],
            [-0.11060664309660323, 1.157823702216272, -0.11060664309660294],
            [-0.016493938717834573, -0.016493938717834257, 1.2519364065950405],
        ];
        let (lo, hi) = (-12.47393, 4.026069);
        let sigmoid = |x: f64| {
            15.5 * x.powi(6) - 40.14 * x.powi(5) + 31.96 * x.powi(4) - 6.868 * x.powi(3) + 0.4298 * x * x + 0.1191 * x
                - 0.00232
        };
        let v = by_cols(&inset, by_cols(&srgb_to_rec2020, v));
        let v = v.map(|x| sigmoid(((x.max(1e-10).log2() - lo) / (hi - lo)).clamp(0.0, 1.0)));
        let v = by_cols(&rec2020_to_srgb, by_cols(&outset, v).map(|x| x.max(0.0).powf(2.2)));
        v.map(|x| x.clamp(0.0, 1.0))
    }

    fn arr(c: Rgb) -> [f64; 3] {
        [c.x as f64, c.y as f64, c.z as f64]
    }

    #[test]
    fn every_curve_takes_zero_to_zero() {
        for t in [Tonemap::Clamp, Tonemap::Aces, Tonemap::Agx] {
            assert_eq!(t.apply(Rgb::ZERO), Rgb::ZERO, "{t}");
            assert_eq!(DisplayOptions { exposure: 3.0, tonemap: t }.encode(Rgb::ZERO), [0; 3], "{t}");
        }
    }

    #[test]
    fn clamp_clips_and_aces_matches_its_closed_form() {
        assert_eq!(Tonemap::Clamp.apply(Rgb::new(2.0, 0.5, -1.0)), Rgb::new(1.0, 0.5, 0.0));
        // (2.51 + 0.03) / (2.43 + 0.59 + 0.14) = 2.54 / 3.16.
        let one = Tonemap::Aces.apply(Rgb::ONE);
        assert!((one.x as f64 - 2.54 / 3.16).abs() < 1e-6 && (one.x - 0.803_797).abs() < 1e-5, "{one:?}");
        assert_eq!(Tonemap::Aces.apply(Rgb::splat(1e6)), Rgb::ONE);
        assert_eq!(Tonemap::Aces.apply(Rgb::splat(f32::INFINITY)), Rgb::ONE);
    }

    #[test]
    fn agx_matches_three_js_formulas() {
        let colours = [
            [0.01, 0.01, 0.01],
            [0.18, 0.18, 0.18],
            [0.5, 0.5, 0.5],
            [1.0, 1.0, 1.0],
            [4.0, 4.0, 4.0],
            [1.0, 0.0, 0.0],
            [0.2, 0.5, 0.9],
            [30.0, 2.0, 0.05],
        ];
        for c in colours {
            let got = arr(Tonemap::Agx.apply(Rgb::new(c[0] as f32, c[1] as f32, c[2] as f32)));
            let want = agx_reference(c);
            for k in 0..3 {
                assert!((got[k] - want[k]).abs() < 2e-5, "agx({c:?}) = {got:?}, three.js's formulas give {want:?}");
            }
        }
        // Values from the same formulas evaluated once outside Rust: mid grey comes out at about
        // 0.2145 linear (sRGB code 128), pure red desaturates.
        let grey = arr(Tonemap::Agx.apply(Rgb::splat(0.18)));
        assert!((grey[0] - 0.214_548_6).abs() < 2e-5 && (grey[2] - 0.214_499_2).abs() < 2e-5, "{grey:?}");
        assert_eq!(DisplayOptions::default().encode(Rgb::splat(0.18)), [128; 3]);
        let red = arr(Tonemap::Agx.apply(Rgb::new(1.0, 0.0, 0.0)));
        for (g, w) in red.iter().zip([0.723_275_7, 0.105_847_2, 0.066_735_6]) {
            assert!((g - w).abs() < 2e-5, "{red:?}");
        }
        assert_eq!(Tonemap::Agx.apply(Rgb::splat(1e9)), Tonemap::Agx.apply(Rgb::splat(f32::INFINITY)));
    }

    #[test]
    fn curves_are_monotone_and_stay_in_the_unit_interval() {
        for t in [Tonemap::Clamp, Tonemap::Aces, Tonemap::Agx] {
            let mut last = -1.0f32;
            for i in 0..=4000 {
                // 2^−14 .. 2^6 in 1/200-stop steps.
                let x = (i as f32 / 200.0 - 14.0).exp2();
                let y = t.apply(Rgb::splat(x));
                for c in [y.x, y.y, y.z] {
                    assert!((0.0..=1.0).contains(&c), "{t}({x}) = {y:?}");
                }
                assert!(y.y >= last, "{t} decreases at {x}: {} after {last}", y.y);
                last = y.y;
            }
            assert!(last > 0.99, "{t} reaches white: {last}");
        }
    }

    #[test]
    fn one_stop_of_exposure_doubles_the_input() {
        let c = Rgb::new(0.07, 0.3, 1.3);
        for t in [Tonemap::Clamp, Tonemap::Aces, Tonemap::Agx] {
            let up = DisplayOptions { exposure: 1.0, tonemap: t };
            let doubled = DisplayOptions { exposure: 0.0, tonemap: t };
            assert_eq!(up.encode(c), doubled.encode(c * 2.0), "{t}");
            let down = DisplayOptions { exposure: -2.0, tonemap: t };
            assert_eq!(down.encode(c), doubled.encode(c * 0.25), "{t}");
        }
    }

    #[test]
    fn srgb_codes_and_odd_values() {
        assert_eq!(srgb8(0.0), 0);
        assert_eq!(srgb8(1.0), 255);
        // sRGB(0.18) = 1.055 · 0.18^(1/2.4) − 0.055 = 0.4614 → 118.
        assert_eq!(srgb8(0.18), 118);
        assert_eq!(srgb8(f32::NAN), 0);
        let d = DisplayOptions::default();
        assert_eq!(d.tonemap, Tonemap::Agx);
        assert_eq!(d.encode(Rgb::new(f32::NAN, f32::NAN, f32::NAN)), [0; 3]);
        assert!(parse_exposure("nan").is_err() && parse_exposure("inf").is_err() && parse_exposure("x").is_err());
        assert_eq!(parse_exposure("-1.5"), Ok(-1.5));
    }
}
