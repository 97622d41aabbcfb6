//! Material textures: 8- or 16-bit images kept as their codes (4 or 8 bytes a texel, RGBA) and
//! decoded at lookup — through the sRGB EOTF for colours (base colour, emission), as code/max for
//! data (metallic-roughness, normals) — with glTF sampler wrap modes and filter (nearest, or
//! bilinear for LINEAR; no mipmaps: a pixel's many samples average the texels under it).
//!
//! Coordinates: glTF UV (0, 0) is the image's top-left corner and v grows downwards, which is
//! also the order of the decoded rows (row 0 first), so no flip is needed. Texel (i, j) has its
//! centre at uv = ((i + ½)/W, (j + ½)/H); wrapping applies to the integer texel indices of the
//! bilinear footprint, as OpenGL does.

use std::sync::OnceLock;

use glam::Vec2;

use crate::error::{Error, Result};
use crate::Rgb;

/// A glTF sampler wrap mode (`wrapS`/`wrapT`): Repeat = 10497, MirroredRepeat = 33648,
/// ClampToEdge = 33071; glTF's default is Repeat.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Wrap {
    /// Texel index i ↦ i mod W (GL_REPEAT, 10497).
    #[default]
    Repeat,
    /// Period 2W, mirrored every other tile: i ↦ m if m < W else 2W − 1 − m, m = i mod 2W (33648).
    MirroredRepeat,
    /// i ↦ clamp(i, 0, W − 1) (GL_CLAMP_TO_EDGE, 33071).
    ClampToEdge,
}

impl Wrap {
    /// The wrap mode of a glTF/OpenGL enum value; anything else is an input error.
    pub fn from_gl(code: u32) -> Result<Wrap> {
        match code {
            10497 => Ok(Wrap::Repeat),
            33648 => Ok(Wrap::MirroredRepeat),
            33071 => Ok(Wrap::ClampToEdge),
            other => Err(Error::input(format!(
                "texture sampler wrap mode {other} is not one of 10497 (REPEAT), 33648 \
                 (MIRRORED_REPEAT), 33071 (CLAMP_TO_EDGE)"
            ))),
        }
    }

    /// The glTF/OpenGL enum value of this mode.
    pub fn gl(self) -> u32 {
        match self {
            Wrap::Repeat => 10497,
            Wrap::MirroredRepeat => 33648,
            Wrap::ClampToEdge => 33071,
        }
    }

    /// Maps texel index `i` into [0, size) (size ≥ 1).
    fn apply(self, i: i64, size: i64) -> usize {
        let j = match self {
            Wrap::Repeat => i.rem_euclid(size),
            Wrap::MirroredRepeat => {
                let m = i.rem_euclid(2 * size);
                if m < size {
                    m
                } else {
                    2 * size - 1 - m
                }
            }
            Wrap::ClampToEdge => i.clamp(0, size - 1),
        };
        j as usize
    }
}

impl From<gltf::texture::WrappingMode> for Wrap {
    /// The same mode as the `gltf` crate's enum.
    fn from(m: gltf::texture::WrappingMode) -> Self {
        match m {
            gltf::texture::WrappingMode::Repeat => Wrap::Repeat,
            gltf::texture::WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,
            gltf::texture::WrappingMode::ClampToEdge => Wrap::ClampToEdge,
        }
    }
}

/// How a texture's codes map to values: colours are sRGB-encoded, data (metallic-roughness,
/// normals) linear (glTF 2.0 §3.9.3); alpha is linear either way.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ColorSpace {
    /// value = EOTF(code/max) (IEC 61966-2-1).
    #[default]
    Srgb,
    /// value = code/max.
    Linear,
}

/// A sampler's filter: glTF NEAREST (9728) reads the texel containing the point, LINEAR (9729)
/// blends the four around it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Filter {
    /// The texel containing (u·W, v·H).
    Nearest,
    /// Bilinear between texel centres.
    #[default]
    Linear,
}

/// The texel codes, RGBA (grey replicated, missing alpha opaque).
#[derive(Clone, Debug, PartialEq)]
enum Codes {
    U8(Vec<[u8; 4]>),
    U16(Vec<[u16; 4]>),
}

/// The sRGB EOTF on [0, 1]: c/12.92 for c ≤ 0.04045, else ((c + 0.055)/1.055)^2.4 (IEC 61966-2-1).
pub fn srgb_to_linear(c: f32) -> f32 {
    srgb_to_linear_f64(c as f64) as f32
}

/// The exact piecewise sRGB EOTF in f64 (the LUTs are filled from this).
fn srgb_to_linear_f64(c: f64) -> f64 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Decoded value of each 8-bit sRGB code: LUT[b] = EOTF(b/255).
fn lut8() -> &'static [f32; 256] {
    static LUT: OnceLock<[f32; 256]> = OnceLock::new();
    LUT.get_or_init(|| std::array::from_fn(|b| srgb_to_linear_f64(b as f64 / 255.0) as f32))
}

/// Decoded value of each 16-bit sRGB code: LUT[b] = EOTF(b/65535) (256 KiB, built on first use).
fn lut16() -> &'static [f32] {
    static LUT: OnceLock<Vec<f32>> = OnceLock::new();
    LUT.get_or_init(|| (0..=u16::MAX).map(|b| srgb_to_linear_f64(b as f64 / 65535.0) as f32).collect())
}

/// The linear value of an 8-bit sRGB code, EOTF(b/255), from a precomputed table.
pub fn srgb8_to_linear(b: u8) -> f32 {
    lut8()[b as usize]
}

/// A texture of `width × height` texels (row 0 = top, glTF v = 0) with wrap modes, a filter and
/// the colour space its RGB codes decode in.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    width: u32,
    height: u32,
    codes: Codes,
    space: ColorSpace,
    filter: Filter,
    wrap_s: Wrap,
    wrap_t: Wrap,
}

/// Checks the dimensions and channel count against the length of the pixel buffer.
fn check_layout(width: u32, height: u32, len: usize, channels: usize) -> Result<usize> {
    if width == 0 || height == 0 {
        return Err(Error::input(format!("texture has an empty size {width}×{height}")));
    }
    if !(1..=4).contains(&channels) {
        return Err(Error::input(format!(
            "texture has {channels} channels; expected 1 (grey), 2 (grey+alpha), 3 (RGB) or 4 (RGBA)"
        )));
    }
    let texels = (width as usize)
        .checked_mul(height as usize)
        .ok_or_else(|| Error::input(format!("texture size {width}×{height} is too large")))?;
    let want = texels
        .checked_mul(channels)
        .ok_or_else(|| Error::input(format!("texture size {width}×{height} is too large")))?;
    if len != want {
        return Err(Error::input(format!(
            "texture pixel buffer holds {len} values; {width}×{height}×{channels} needs {want}"
        )));
    }
    Ok(texels)
}

/// Interleaved codes as RGBA: grey replicated to RGB, alpha `opaque` where the image has none.
fn rgba<T: Copy>(data: &[T], channels: usize, opaque: T) -> Vec<[T; 4]> {
    data.chunks_exact(channels)
        .map(|px| match channels {
            1 => [px[0], px[0], px[0], opaque],
            2 => [px[0], px[0], px[0], px[1]],
            3 => [px[0], px[1], px[2], opaque],
            _ => [px[0], px[1], px[2], px[3]],
        })
        .collect()
}

impl Texture {
    /// From 8-bit sRGB pixels, row-major from the top row, `channels` ∈ 1..=4 interleaved
    /// (grey, grey+alpha, RGB, RGBA); each code b decodes to EOTF(b/255).
    pub fn from_rgba8(
        width: u32,
        height: u32,
        data: &[u8],
        channels: usize,
        wrap_s: Wrap,
        wrap_t: Wrap,
    ) -> Result<Self> {
        check_layout(width, height, data.len(), channels)?;
        let codes = Codes::U8(rgba(data, channels, u8::MAX));
        Ok(Texture { width, height, codes, space: ColorSpace::Srgb, filter: Filter::Linear, wrap_s, wrap_t })
    }

    /// From 16-bit sRGB pixels (as [`Texture::from_rgba8`]); each code b decodes to EOTF(b/65535).
    pub fn from_rgba16(
        width: u32,
        height: u32,
        data: &[u16],
        channels: usize,
        wrap_s: Wrap,
        wrap_t: Wrap,
    ) -> Result<Self> {
        check_layout(width, height, data.len(), channels)?;
        let codes = Codes::U16(rgba(data, channels, u16::MAX));
        Ok(Texture { width, height, codes, space: ColorSpace::Srgb, filter: Filter::Linear, wrap_s, wrap_t })
    }

    /// The same texture decoding its RGB codes in `space`.
    pub fn in_space(mut self, space: ColorSpace) -> Self {
        self.space = space;
        self
    }

    /// The same texture looked up with `filter`.
    pub fn with_filter(mut self, filter: Filter) -> Self {
        self.filter = filter;
        self
    }

    /// The colour space of its RGB codes.
    pub fn space(&self) -> ColorSpace {
        self.space
    }

    /// The filter of its lookups.
    pub fn filter(&self) -> Filter {
        self.filter
    }

    /// Width W in texels.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height H in texels.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The wrap modes (s = u direction, t = v direction).
    pub fn wrap(&self) -> (Wrap, Wrap) {
        (self.wrap_s, self.wrap_t)
    }

    /// The index of the texel at column `x`, row `y`, wrapped by the texture's modes.
    #[inline]
    fn index(&self, x: i64, y: i64) -> usize {
        let i = self.wrap_s.apply(x, self.width as i64);
        let j = self.wrap_t.apply(y, self.height as i64);
        j * self.width as usize + i
    }

    /// The decoded RGB of the texel at column `x`, row `y` (row 0 = top), wrapped by the
    /// texture's modes.
    pub fn texel(&self, x: i64, y: i64) -> Rgb {
        let k = self.index(x, y);
        match (&self.codes, self.space) {
            (Codes::U8(c), ColorSpace::Srgb) => {
                let lut = lut8();
                let [r, g, b, _] = c[k];
                Rgb::new(lut[r as usize], lut[g as usize], lut[b as usize])
            }
            (Codes::U8(c), ColorSpace::Linear) => {
                let [r, g, b, _] = c[k];
                Rgb::new(r as f32, g as f32, b as f32) / 255.0
            }
            (Codes::U16(c), ColorSpace::Srgb) => {
                let lut = lut16();
                let [r, g, b, _] = c[k];
                Rgb::new(lut[r as usize], lut[g as usize], lut[b as usize])
            }
            (Codes::U16(c), ColorSpace::Linear) => {
                let [r, g, b, _] = c[k];
                Rgb::new(r as f32, g as f32, b as f32) / 65535.0
            }
        }
    }

    /// The texel's alpha, code/max (linear in every colour space).
    pub fn alpha(&self, x: i64, y: i64) -> f32 {
        let k = self.index(x, y);
        match &self.codes {
            Codes::U8(c) => c[k][3] as f32 / 255.0,
            Codes::U16(c) => c[k][3] as f32 / 65535.0,
        }
    }

    /// The lookup at `uv` with the texture's filter ([`Texture::sample_nearest`] or
    /// [`Texture::sample_bilinear`]).
    #[inline]
    pub fn sample(&self, uv: Vec2) -> Rgb {
        match self.filter {
            Filter::Nearest => self.sample_nearest(uv),
            Filter::Linear => self.sample_bilinear(uv),
        }
    }

    /// The alpha at `uv`, filtered as [`Texture::sample`] filters colour (cut-outs read it).
    #[inline]
    pub fn sample_alpha(&self, uv: Vec2) -> f32 {
        match self.filter {
            Filter::Nearest => {
                let (x, y) = self.nearest(uv);
                self.alpha(x, y)
            }
            Filter::Linear => self.bilinear(uv, |x, y| self.alpha(x, y)),
        }
    }

    /// The texel containing (u·W, v·H), wrapped; non-finite uv reads as (0, 0).
    pub fn sample_nearest(&self, uv: Vec2) -> Rgb {
        let (x, y) = self.nearest(uv);
        self.texel(x, y)
    }

    /// Bilinear lookup: x = u·W − ½, y = v·H − ½, blending the four texels around (x, y) after
    /// wrapping their indices; non-finite uv reads as (0, 0).
    pub fn sample_bilinear(&self, uv: Vec2) -> Rgb {
        self.bilinear(uv, |x, y| self.texel(x, y))
    }

    /// Column and row of the texel containing (u·W, v·H), before wrapping.
    #[inline]
    fn nearest(&self, uv: Vec2) -> (i64, i64) {
        let (u, v) = if uv.is_finite() { (uv.x as f64, uv.y as f64) } else { (0.0, 0.0) };
        // `as` saturates: absurd uv still lands on a valid (wrapped or clamped) texel.
        ((u * self.width as f64).floor() as i64, (v * self.height as f64).floor() as i64)
    }

    /// The bilinear blend of `fetch` (colour or alpha) over the four texels around uv.
    #[inline]
    fn bilinear<T>(&self, uv: Vec2, fetch: impl Fn(i64, i64) -> T) -> T
    where
        T: std::ops::Mul<f32, Output = T> + std::ops::Add<Output = T>,
    {
        // f64 so that the fractional position survives large repeat counts (u = 1000.3).
        let (u, v) = if uv.is_finite() { (uv.x as f64, uv.y as f64) } else { (0.0, 0.0) };
        let x = u * self.width as f64 - 0.5;
        let y = v * self.height as f64 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
        // `as` saturates: absurd uv still lands on a valid (wrapped or clamped) texel.
        let (x0, y0) = (x0 as i64, y0 as i64);
        let (x1, y1) = (x0.saturating_add(1), y0.saturating_add(1));
        let top = fetch(x0, y0) * (1.0 - fx) + fetch(x1, y0) * fx;
        let bottom = fetch(x0, y1) * (1.0 - fx) + fetch(x1, y1) * fx;
        top * (1.0 - fy) + bottom * fy
    }

    /// The largest decoded value of each RGB channel over all texels.
    pub fn max_texel(&self) -> Rgb {
        self.fold(Rgb::splat(f32::NEG_INFINITY), Rgb::max)
    }

    /// The smallest decoded value of each RGB channel over all texels.
    pub fn min_texel(&self) -> Rgb {
        self.fold(Rgb::splat(f32::INFINITY), Rgb::min)
    }

    fn fold(&self, init: Rgb, f: impl Fn(Rgb, Rgb) -> Rgb) -> Rgb {
        let (w, h) = (self.width as i64, self.height as i64);
        (0..h).flat_map(|y| (0..w).map(move |x| (x, y))).fold(init, |acc, (x, y)| f(acc, self.texel(x, y)))
    }

    /// Bytes held: the struct plus 4 (8-bit) or 8 (16-bit) bytes per texel.
    pub fn memory_bytes(&self) -> usize {
        std::mem::size_of::<Self>()
            + match &self.codes {
                Codes::U8(c) => std::mem::size_of_val(c.as_slice()),
                Codes::U16(c) => std::mem::size_of_val(c.as_slice()),
            }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Rgb, b: Rgb) -> bool {
        (a - b).abs().max_element() < 1e-6
    }

    #[test]
    fn srgb_decode() {
        assert_eq!(srgb8_to_linear(0), 0.0);
        assert_eq!(srgb8_to_linear(255), 1.0);
        // 128/255 = 0.50196 → ((0.50196 + 0.055)/1.055)^2.4 = 0.2158605
        assert!((srgb8_to_linear(128) - 0.215_860_5).abs() < 1e-6);
        // The linear segment: 10/255 = 0.0392 ≤ 0.04045 → 0.0392/12.92.
        assert!((srgb8_to_linear(10) - (10.0 / 255.0) / 12.92).abs() < 1e-9);
        // The two pieces meet (continuity at the breakpoint, to 1e-7).
        let a = 0.04045f64;
        assert!((a / 12.92 - ((a + 0.055) / 1.055).powf(2.4)).abs() < 1e-7);
        let t = Texture::from_rgba16(1, 1, &[0, 32896, 65535], 3, Wrap::Repeat, Wrap::Repeat).unwrap();
        // 32896/65535 = 128/255 exactly.
        assert!(close(t.texel(0, 0), Rgb::new(0.0, 0.215_860_5, 1.0)));
    }

    /// A 4×2 texture with distinct linear texels: row 0 = codes 0, 60, 120, 180 in red; row 1
    /// the same in green.
    fn strip(ws: Wrap, wt: Wrap) -> Texture {
        let mut data = Vec::new();
        for row in 0..2 {
            for col in 0..4u8 {
                let c = col * 60;
                let px = if row == 0 { [c, 0, 0, 255] } else { [0, c, 0, 255] };
                data.extend_from_slice(&px);
            }
        }
        Texture::from_rgba8(4, 2, &data, 4, ws, wt).unwrap()
    }

    #[test]
    fn texel_centres_return_the_texel_and_origin_is_top_left() {
        let t = strip(Wrap::ClampToEdge, Wrap::ClampToEdge);
        for j in 0..2 {
            for i in 0..4 {
                let uv = Vec2::new((i as f32 + 0.5) / 4.0, (j as f32 + 0.5) / 2.0);
                assert!(close(t.sample_bilinear(uv), t.texel(i, j)), "({i},{j})");
            }
        }
        // Top-left texel (row 0 is red) at small v; row 1 (green) at large v.
        let top = t.sample_bilinear(Vec2::new(0.875, 0.25));
        assert!(top.x > 0.0 && top.y == 0.0);
        let bottom = t.sample_bilinear(Vec2::new(0.875, 0.75));
        assert!(bottom.y > 0.0 && bottom.x == 0.0);
        // Halfway between two centres is their mean.
        let mid = t.sample_bilinear(Vec2::new(0.5, 0.25));
        assert!(close(mid, (t.texel(1, 0) + t.texel(2, 0)) * 0.5));
    }

    #[test]
    fn wrap_modes() {
        // u = −0.25 → x = −1.5 (between indices −2 and −1); u = 1.25 → x = 4.5 (4 and 5).
        let v = 0.25; // row 0 centre
        let at = |t: &Texture, u: f32| t.sample_bilinear(Vec2::new(u, v));
        let r = |t: &Texture, i: i64| t.texel(i, 0);

        let t = strip(Wrap::Repeat, Wrap::Repeat);
        assert!(close(at(&t, -0.25), (r(&t, 2) + r(&t, 3)) * 0.5));
        assert!(close(at(&t, 1.25), (r(&t, 0) + r(&t, 1)) * 0.5));
        assert!(close(at(&t, 1000.375), r(&t, 1)));

        let t = strip(Wrap::MirroredRepeat, Wrap::Repeat);
        assert!(close(at(&t, -0.25), (r(&t, 1) + r(&t, 0)) * 0.5));
        assert!(close(at(&t, 1.25), (r(&t, 3) + r(&t, 2)) * 0.5));
        // Mirroring reproduces u' = 2 − u on [1, 2): 1.25 reads like 0.75.
        assert!(close(at(&t, 1.25), at(&t, 0.75)));
        assert!(close(at(&t, -0.25), at(&t, 0.25)));

        let t = strip(Wrap::ClampToEdge, Wrap::Repeat);
        assert!(close(at(&t, -0.25), r(&t, 0)));
        assert!(close(at(&t, 1.25), r(&t, 3)));

        // wrapT acts on v independently: Repeat v = 1.25 ≡ 0.25 (row 0), Clamp v = 1.25 → row 1.
        let t = strip(Wrap::ClampToEdge, Wrap::Repeat);
        assert!(close(t.sample_bilinear(Vec2::new(0.125, 1.25)), t.texel(0, 0)));
        let t = strip(Wrap::ClampToEdge, Wrap::ClampToEdge);
        assert!(close(t.sample_bilinear(Vec2::new(0.125, 1.25)), t.texel(0, 1)));
        // Garbage uv never panics.
        for uv in [Vec2::NAN, Vec2::splat(f32::INFINITY), Vec2::splat(-3e38)] {
            assert!(t.sample_bilinear(uv).is_finite());
        }
    }

    #[test]
    fn gl_codes_layout_errors_and_memory() {
        for w in [Wrap::Repeat, Wrap::MirroredRepeat, Wrap::ClampToEdge] {
            assert_eq!(Wrap::from_gl(w.gl()).unwrap(), w);
        }
        assert_eq!(Wrap::from_gl(33071).unwrap(), Wrap::ClampToEdge);
        assert!(Wrap::from_gl(9729).is_err());
        assert!(Texture::from_rgba8(2, 2, &[0; 11], 3, Wrap::Repeat, Wrap::Repeat).is_err());
        assert!(Texture::from_rgba8(0, 2, &[], 3, Wrap::Repeat, Wrap::Repeat).is_err());
        assert!(Texture::from_rgba8(1, 1, &[0; 5], 5, Wrap::Repeat, Wrap::Repeat).is_err());
        let g = Texture::from_rgba8(2, 1, &[255, 0, 128, 7], 2, Wrap::Repeat, Wrap::Repeat).unwrap();
        assert!(close(g.texel(0, 0), Rgb::ONE));
        assert!(close(g.texel(1, 0), Rgb::splat(srgb8_to_linear(128))));
        let t = strip(Wrap::Repeat, Wrap::Repeat);
        assert!(t.memory_bytes() >= 8 * 4);
        assert!(t.memory_bytes() < 8 * 4 + 256);
    }

    #[test]
    fn linear_space_nearest_filter_and_alpha() {
        let t = Texture::from_rgba8(2, 1, &[51, 102, 255, 128, 0, 0, 0, 0], 4, Wrap::Repeat, Wrap::Repeat)
            .unwrap()
            .in_space(ColorSpace::Linear);
        assert!(close(t.texel(0, 0), Rgb::new(0.2, 0.4, 1.0)));
        assert!((t.alpha(0, 0) - 128.0 / 255.0).abs() < 1e-7);
        let n = t.clone().with_filter(Filter::Nearest);
        // Nearest: the texel containing the point, even next to the boundary.
        assert_eq!(n.sample(Vec2::new(0.49, 0.5)), t.texel(0, 0));
        assert_eq!(n.sample(Vec2::new(0.51, 0.5)), t.texel(1, 0));
        assert_eq!(n.sample(Vec2::new(1.25, 0.5)), t.texel(0, 0));
        // Bilinear blends them at the boundary.
        assert!(close(t.sample(Vec2::new(0.5, 0.5)), (t.texel(0, 0) + t.texel(1, 0)) * 0.5));
        // Alpha is filtered as colour is: nearest picks a texel's, bilinear blends them.
        assert_eq!(n.sample_alpha(Vec2::new(0.49, 0.5)), t.alpha(0, 0));
        assert_eq!(n.sample_alpha(Vec2::new(0.51, 0.5)), 0.0);
        assert!((t.sample_alpha(Vec2::new(0.5, 0.5)) - 64.0 / 255.0).abs() < 1e-6);
        let g =
            Texture::from_rgba16(1, 1, &[65535], 1, Wrap::Repeat, Wrap::Repeat).unwrap().in_space(ColorSpace::Linear);
        assert_eq!(g.texel(0, 0), Rgb::ONE);
        assert_eq!(g.alpha(0, 0), 1.0);
    }
}
