//! Surface reflection: the physically plausible Phong BRDF ([`Phong`]), materials mapped from glTF
//! ([`Material`], SPEC section 4) and their textures ([`Texture`]).
//!
//! A pbrMetallicRoughness material keeps its factors ([`Pbr`]) so that its textures apply per
//! texel *before* the mapping onto (ρd, ρs, n): base colour c = factor·texel, metallic m =
//! factor·B, roughness r = factor·G, then ρs = mix(0.04, c, m), ρd = c(1 − m)(1 − ρs),
//! n = 2/α² − 2: the diffuse lobe gets what the specular one does not reflect, as glTF's model
//! implies, so ρd + ρs ≤ 1 for every base colour ≤ 1 and stock assets need no rescaling.
//! A material given as `extras.phong` keeps its (ρd, ρs, n); its base-colour texture scales ρd
//! and a metallic-roughness texture does not apply (there are no factors to scale).
//!
//! Energy conservation (ρd + ρs ≤ 1 in every channel) is enforced by scaling ρd and ρs *together
//! and uniformly* by 1 / max_c(ρd_c + ρs_c): that keeps the material's hue and its diffuse/specular
//! balance and only darkens it, where a per-channel fix would shift its colour.
//!
//! A primitive without a material gets [`Material::default`], glTF 2.0's default material (every
//! property at its schema default: baseColorFactor 1, metallicFactor 1, roughnessFactor 1), which
//! maps to ρd = 0, ρs = 1, n = 0: a uniform lobe over the hemisphere about the mirror direction,
//! f = 1/π there (a white Lambertian at normal incidence, losing the lobe's part below the surface
//! at oblique incidence).

pub mod phong;
pub mod texture;

pub use phong::{BsdfSample, Phong, MAX_EXPONENT};
pub use texture::{ColorSpace, Filter, Texture, Wrap};

use glam::{Vec2, Vec3};

use crate::error::{Error, Result};
use crate::Rgb;

/// The dielectric specular reflectance of the metallic-roughness model: ρs = mix(0.04, c, m).
pub const DIELECTRIC_F0: f32 = 0.04;

/// A warning is raised only when ρd + ρs exceeds 1 by more than this, so that f32 rounding of an
/// exactly conserving material (e.g. baseColor 0.96, metallic 0) stays silent; it is still scaled.
const CONSERVATION_SLACK: f32 = 1e-4;

/// Which texture a material reads and through which UV set: glTF `textures[index]`,
/// `TEXCOORD_<tex_coord>`, with an optional `KHR_texture_transform`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextureRef {
    /// Index into the glTF document's `textures` array (into [`crate::scene::Scene::textures`]
    /// once loaded).
    pub index: usize,
    /// The texture-coordinate set (`TEXCOORD_n`) the lookup uses (after the transform's override).
    pub tex_coord: u32,
    /// `KHR_texture_transform`, applied to the UVs before the lookup.
    pub transform: Option<UvTransform>,
}

impl TextureRef {
    /// A reference to `index` through `TEXCOORD_<tex_coord>`, untransformed.
    pub fn new(index: usize, tex_coord: u32) -> Self {
        TextureRef { index, tex_coord, transform: None }
    }

    /// The UVs the lookup uses: `uv` through the transform, if any.
    #[inline]
    pub fn uv(&self, uv: Vec2) -> Vec2 {
        self.transform.map_or(uv, |t| t.apply(uv))
    }
}

/// `KHR_texture_transform`: uv' = T·R·S·uv with T the offset, R the rotation by `rotation` rad
/// (u' = cos·u + sin·v, v' = −sin·u + cos·v) and S the scale: the affine map
/// u' = a·u + b·v + c, v' = d·u + e·v + f.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvTransform {
    /// (a, b, c, d, e, f).
    pub m: [f32; 6],
}

impl UvTransform {
    /// The map of the extension's `offset`, `rotation` (radians) and `scale`.
    pub fn new(offset: [f32; 2], rotation: f32, scale: [f32; 2]) -> Self {
        let (s, c) = rotation.sin_cos();
        UvTransform { m: [c * scale[0], s * scale[1], offset[0], -s * scale[0], c * scale[1], offset[1]] }
    }

    /// The transformed coordinates.
    #[inline]
    pub fn apply(&self, uv: Vec2) -> Vec2 {
        let [a, b, c, d, e, f] = self.m;
        Vec2::new(a * uv.x + b * uv.y + c, d * uv.x + e * uv.y + f)
    }
}

/// The factors of a pbrMetallicRoughness material, which its textures multiply per texel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pbr {
    /// baseColorFactor (RGB).
    pub base_color: Rgb,
    /// metallicFactor ∈ [0, 1].
    pub metallic: f32,
    /// roughnessFactor ∈ [0, 1].
    pub roughness: f32,
}

/// `normalTexture`: the tangent-space normal n = normalize((2c − 1)·(scale, scale, 1)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormalMap {
    /// The texture (linear RGB).
    pub texture: TextureRef,
    /// `scale`, which multiplies the normal's x and y.
    pub scale: f32,
}

impl NormalMap {
    /// The tangent-space normal of a texel c: (2c − 1)·(scale, scale, 1), not normalised.
    #[inline]
    pub fn tangent_space(&self, c: Rgb) -> Vec3 {
        (c * 2.0 - Vec3::ONE) * Vec3::new(self.scale, self.scale, 1.0)
    }
}

/// A surface material: Phong parameters with ρd + ρs ≤ 1 per channel, 0 ≤ n ≤ 10⁶, the textures
/// that modulate them, a normal map and emission.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// The glTF material's name (or a generated one), used in messages.
    pub name: String,
    /// Diffuse reflectance ρd (linear RGB, before the texture).
    pub rho_d: Rgb,
    /// Specular reflectance ρs (linear RGB).
    pub rho_s: Rgb,
    /// Phong exponent n ∈ [0, 10⁶].
    pub exponent: f32,
    /// glTF `baseColorTexture` (texels are linear after sRGB decoding): × the base colour
    /// before the mapping, or × ρd for an `extras.phong` material.
    pub base_color_texture: Option<TextureRef>,
    /// The metallic-roughness factors the textures multiply; None for `extras.phong`.
    pub pbr: Option<Pbr>,
    /// glTF `metallicRoughnessTexture` (B = metallic, G = roughness, linear).
    pub metallic_roughness_texture: Option<TextureRef>,
    /// glTF `normalTexture`.
    pub normal_map: Option<NormalMap>,
    /// Emitted radiance: emissiveFactor × `KHR_materials_emissive_strength` (× the emissive
    /// texture's texel where there is one).
    pub emission: Rgb,
    /// glTF `emissiveTexture` (sRGB).
    pub emissive_texture: Option<TextureRef>,
    /// glTF `occlusionTexture`, kept to be listed; a path tracer computes occlusion itself.
    pub occlusion_texture: Option<TextureRef>,
}

impl Default for Material {
    /// glTF 2.0's default material: baseColor 1, metallic 1, roughness 1 → ρd = 0, ρs = 1, n = 0.
    fn default() -> Self {
        Material {
            name: "default".to_string(),
            rho_d: Rgb::ZERO,
            rho_s: Rgb::ONE,
            exponent: 0.0,
            base_color_texture: None,
            pbr: Some(Pbr { base_color: Rgb::ONE, metallic: 1.0, roughness: 1.0 }),
            metallic_roughness_texture: None,
            normal_map: None,
            emission: Rgb::ZERO,
            emissive_texture: None,
            occlusion_texture: None,
        }
    }
}

/// The mapping of SPEC section 4 at one point: ρs = mix(0.04, c, m), ρd = c(1 − m)(1 − ρs)
/// and n = 2/α² − 2 (α = r²), before conservation.
fn metallic_roughness(c: Rgb, metallic: f32, roughness: f32) -> (Rgb, Rgb, f32) {
    let rho_s = Rgb::splat(DIELECTRIC_F0).lerp(c, metallic);
    (c * (1.0 - metallic) * (Rgb::ONE - rho_s), rho_s, roughness_to_exponent(roughness))
}

/// x clamped to [0, 1], NaN → 0 (f32::clamp would keep a NaN; a NaN texel reads as black).
#[inline]
fn unit(x: f32) -> f32 {
    if x.is_nan() {
        0.0
    } else {
        x.clamp(0.0, 1.0)
    }
}

/// Scales ρd and ρs by k = 1/max_c(ρd_c + ρs_c) when that maximum exceeds 1; returns the new pair
/// and the maximum it found.
fn conserve(rho_d: Rgb, rho_s: Rgb) -> (Rgb, Rgb, f32) {
    let m = (rho_d + rho_s).max_element();
    if m > 1.0 {
        let k = 1.0 / m;
        (rho_d * k, rho_s * k, m)
    } else {
        (rho_d, rho_s, m)
    }
}

/// Appends `more` to an optional warning, "; "-separated.
fn add_warning(w: &mut Option<String>, more: String) {
    match w {
        Some(s) => {
            s.push_str("; ");
            s.push_str(&more);
        }
        None => *w = Some(more),
    }
}

/// An input error about material `name`.
fn bad(name: &str, what: impl std::fmt::Display) -> Error {
    Error::input(format!("material \"{name}\": {what}"))
}

/// Checks that every component of `v` is finite and ≥ 0.
fn check_nonneg(name: &str, field: &str, v: &[f32]) -> Result<()> {
    if v.iter().all(|x| x.is_finite() && *x >= 0.0) {
        Ok(())
    } else {
        Err(bad(name, format!("{field} {v:?} must be finite and non-negative")))
    }
}

impl Material {
    /// From `extras.phong = {diffuse, specular, exponent}`: ρd = diffuse, ρs = specular, n =
    /// exponent (clamped to 10⁶ with a warning), then scaled to ρd + ρs ≤ 1 with a warning.
    /// Negative or non-finite values are input errors naming the material.
    pub fn from_phong_extras(
        name: &str,
        diffuse: [f32; 3],
        specular: [f32; 3],
        exponent: f32,
    ) -> Result<(Material, Option<String>)> {
        check_nonneg(name, "extras.phong.diffuse", &diffuse)?;
        check_nonneg(name, "extras.phong.specular", &specular)?;
        if !(exponent.is_finite() && exponent >= 0.0) {
            return Err(bad(name, format!("extras.phong.exponent {exponent} must be finite and ≥ 0")));
        }
        let mut warning = None;
        let exponent = if exponent > MAX_EXPONENT {
            add_warning(
                &mut warning,
                format!("material \"{name}\": Phong exponent {exponent} clamped to {MAX_EXPONENT}"),
            );
            MAX_EXPONENT
        } else {
            exponent
        };
        Ok(Self::finish(name, Rgb::from_array(diffuse), Rgb::from_array(specular), exponent, warning))
    }

    /// From pbrMetallicRoughness: ρs = mix(0.04, c, m), ρd = c·(1 − m)·(1 − ρs), n = 2/α² − 2 with
    /// α = roughness², clamped to [0, 10⁶]; c = baseColor.rgb (alpha is ignored). Then scaled to
    /// ρd + ρs ≤ 1 with a warning. Negative/non-finite colour or metallic/roughness outside [0, 1]
    /// are input errors naming the material.
    pub fn from_metallic_roughness(
        name: &str,
        base_color: [f32; 4],
        metallic: f32,
        roughness: f32,
    ) -> Result<(Material, Option<String>)> {
        check_nonneg(name, "baseColorFactor", &base_color[..3])?;
        for (field, v) in [("metallicFactor", metallic), ("roughnessFactor", roughness)] {
            if !(0.0..=1.0).contains(&v) {
                return Err(bad(name, format!("{field} {v} must be in [0, 1]")));
            }
        }
        let c = Rgb::new(base_color[0], base_color[1], base_color[2]);
        let (rho_d, rho_s, n) = metallic_roughness(c, metallic, roughness);
        let (mut m, w) = Self::finish(name, rho_d, rho_s, n, None);
        m.pbr = Some(Pbr { base_color: c, metallic, roughness });
        Ok((m, w))
    }

    /// Enforces energy conservation and assembles the material.
    fn finish(
        name: &str,
        rho_d: Rgb,
        rho_s: Rgb,
        exponent: f32,
        mut warning: Option<String>,
    ) -> (Material, Option<String>) {
        let (d, s, m) = conserve(rho_d, rho_s);
        if m > 1.0 + CONSERVATION_SLACK {
            add_warning(
                &mut warning,
                format!(
                    "material \"{name}\": diffuse + specular reflectance reaches {m:.4} (> 1 breaks \
                     energy conservation); both scaled by {:.4}",
                    1.0 / m
                ),
            );
        }
        let mat = Material { name: name.to_string(), rho_d: d, rho_s: s, exponent, pbr: None, ..Material::default() };
        (mat, warning)
    }

    /// The same material reading `tex` as its base-colour texture.
    pub fn with_base_color_texture(mut self, tex: Option<TextureRef>) -> Self {
        self.base_color_texture = tex;
        self
    }

    /// The BRDF at a shading point of an untextured material, or of an `extras.phong` one
    /// under a base-colour texel: ρd·texel (texel clamped to [0, 1], NaN → 0; `None` = 1), ρs,
    /// n, rescaled if needed so ρd + ρs ≤ 1 still holds.
    pub fn phong_at(&self, texel_color: Option<Rgb>) -> Phong {
        let rho_d = match texel_color {
            Some(t) => self.rho_d * Rgb::new(unit(t.x), unit(t.y), unit(t.z)),
            None => self.rho_d,
        };
        // A texel ≤ 1 cannot break conservation, but a hand-built Material might have.
        let (d, s, _) = conserve(rho_d, self.rho_s);
        Phong::new(d, s, self.exponent)
    }

    /// The textures its shading reads: base colour, metallic-roughness (only with pbr factors),
    /// normal, emissive (occlusion is never read).
    pub fn sampled_textures(&self) -> impl Iterator<Item = TextureRef> {
        [
            self.base_color_texture,
            self.pbr.and(self.metallic_roughness_texture),
            self.normal_map.map(|n| n.texture),
            self.emissive_texture,
        ]
        .into_iter()
        .flatten()
    }

    /// Drops the textures that read a UV set above TEXCOORD_1, which embrace does not model;
    /// returns how many it dropped (the material renders with its factors there).
    pub fn drop_textures_above_texcoord_1(&mut self) -> usize {
        let mut dropped = 0;
        let mut keep = |t: &mut Option<TextureRef>| {
            if t.is_some_and(|t| t.tex_coord > 1) {
                *t = None;
                dropped += 1;
            }
        };
        keep(&mut self.base_color_texture);
        keep(&mut self.metallic_roughness_texture);
        keep(&mut self.emissive_texture);
        keep(&mut self.occlusion_texture);
        if self.normal_map.is_some_and(|n| n.texture.tex_coord > 1) {
            self.normal_map = None;
            dropped += 1;
        }
        dropped
    }

    /// Whether the BRDF varies over the surface (a texture feeds its mapping).
    pub fn brdf_textured(&self) -> bool {
        self.base_color_texture.is_some() || (self.pbr.is_some() && self.metallic_roughness_texture.is_some())
    }

    /// The BRDF at a point with base-colour texel `base` and metallic-roughness texel `mr`
    /// (`None` = 1; components clamped to [0, 1], NaN → 0): for a pbrMetallicRoughness material
    /// the mapping of the per-texel c = factor·base, m = factor·mr.B, r = factor·mr.G, scaled
    /// so that ρd + ρs ≤ 1 in every channel; otherwise [`Material::phong_at`] of `base`.
    pub fn phong_at_texels(&self, base: Option<Rgb>, mr: Option<Rgb>) -> Phong {
        let Some(pbr) = self.pbr else { return self.phong_at(base) };
        let c = match base {
            Some(t) => pbr.base_color * Rgb::new(unit(t.x), unit(t.y), unit(t.z)),
            None => pbr.base_color,
        };
        let (m, r) = match mr {
            Some(t) => (pbr.metallic * unit(t.z), pbr.roughness * unit(t.y)),
            None => (pbr.metallic, pbr.roughness),
        };
        let (rho_d, rho_s, n) = metallic_roughness(c, m, r);
        let (d, s, _) = conserve(rho_d, rho_s);
        Phong::new(d, s, n)
    }

    /// The largest ρd + ρs (over channels) any texel can give, from the largest base-colour
    /// texel (per channel) and the smallest metallic texel. ρd + ρs = ρs + (1 − ρs)·c(1 − m)
    /// is at most 1 wherever c ≤ 1 (every texel is), so only a base-colour factor above 1 can
    /// break it, and then most where c is largest.
    /// Above 1 the texels there are scaled down (see [`Material::phong_at_texels`]).
    pub fn worst_reflectance(&self, max_base: Rgb, min_metallic: f32) -> f32 {
        let Some(pbr) = self.pbr else { return (self.rho_d * max_base + self.rho_s).max_element() };
        let c = pbr.base_color * max_base;
        let (lo, hi) = (pbr.metallic * min_metallic, pbr.metallic);
        // The sum is a quadratic in m: 17 values over the texels' range come close to its maximum.
        (0..=16u8)
            .map(|i| {
                let (d, s, _) = metallic_roughness(c, lo + (hi - lo) * f32::from(i) / 16.0, 1.0);
                (d + s).max_element()
            })
            .fold(0.0, f32::max)
    }

    /// The warning for a material some of whose texels break energy conservation (before the
    /// per-texel scaling), if `worst` (see [`Material::worst_reflectance`]) exceeds 1.
    pub fn texel_conservation_warning(&self, worst: f32) -> Option<String> {
        (worst > 1.0 + CONSERVATION_SLACK).then(|| {
            format!(
                "material \"{}\": its textures give diffuse + specular reflectance up to {worst:.4} (> 1 \
                 breaks energy conservation); those texels are scaled down to 1",
                self.name
            )
        })
    }

    /// The emitted radiance at a point with emissive texel `texel` (`None` = 1; negative/NaN → 0).
    #[inline]
    pub fn emission_at(&self, texel: Option<Rgb>) -> Rgb {
        match texel {
            Some(t) => self.emission * Rgb::new(unit(t.x), unit(t.y), unit(t.z)),
            None => self.emission,
        }
    }
}

/// n = 2/α² − 2 with α = roughness² (Blinn-Phong ↔ Beckmann correspondence), clamped to
/// [0, 10⁶]; roughness 0 → 10⁶, roughness 1 → 0.
pub fn roughness_to_exponent(roughness: f32) -> f32 {
    let a2 = (roughness as f64).powi(4);
    // NaN goes to the clamp's upper end too rather than through the division.
    if a2.is_nan() || a2 <= 0.0 {
        return MAX_EXPONENT;
    }
    (2.0 / a2 - 2.0).clamp(0.0, MAX_EXPONENT as f64) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Rgb, b: Rgb) -> bool {
        (a - b).abs().max_element() < 1e-6
    }

    #[test]
    fn metallic_roughness_mapping() {
        // Dielectric: ρd = c·(1 − 0.04), ρs = 0.04, roughness 1 → n = 0.
        let (m, w) = Material::from_metallic_roughness("plastic", [0.5, 0.25, 0.1, 1.0], 0.0, 1.0).unwrap();
        assert!(close(m.rho_d, Rgb::new(0.5, 0.25, 0.1) * 0.96));
        assert!(close(m.rho_s, Rgb::splat(0.04)));
        assert_eq!(m.exponent, 0.0);
        assert!(w.is_none());
        // Metal: ρd = 0, ρs = c, roughness 0 → n clamped to 1e6.
        let (m, w) = Material::from_metallic_roughness("gold", [1.0, 0.78, 0.34, 0.5], 1.0, 0.0).unwrap();
        assert!(close(m.rho_d, Rgb::ZERO));
        assert!(close(m.rho_s, Rgb::new(1.0, 0.78, 0.34)));
        assert_eq!(m.exponent, 1e6);
        assert!(w.is_none());
        // Half metal, roughness 0.5: α = 0.25, n = 2/0.0625 − 2 = 30; ρd = 0.6·0.5·(1 − 0.32).
        let (m, _) = Material::from_metallic_roughness("half", [0.6, 0.6, 0.6, 1.0], 0.5, 0.5).unwrap();
        assert!(close(m.rho_d, Rgb::splat(0.204)));
        assert!(close(m.rho_s, Rgb::splat(0.32)));
        assert!((m.exponent - 30.0).abs() < 1e-4);
        assert_eq!(roughness_to_exponent(1.0), 0.0);
        assert_eq!(roughness_to_exponent(0.0), 1e6);
        // Tiny roughness overflows 2/α² before the clamp: still exactly 1e6, finite.
        assert_eq!(roughness_to_exponent(1e-12), 1e6);
    }

    #[test]
    fn default_material_is_gltf_default() {
        let (m, w) = Material::from_metallic_roughness("default", [1.0; 4], 1.0, 1.0).unwrap();
        assert_eq!(m, Material::default());
        assert!(w.is_none());
    }

    #[test]
    fn energy_conservation_scales_with_named_warning() {
        // The mapping conserves energy for every base colour ≤ 1: a white dielectric is silent.
        let (m, w) = Material::from_metallic_roughness("Snow", [1.0; 4], 0.0, 0.5).unwrap();
        assert!(w.is_none(), "{w:?}");
        assert!(close(m.rho_d + m.rho_s, Rgb::ONE));
        // A base-colour factor above 1 breaks it: ρd + ρs = 1.2·0.96 + 0.04 = 1.192.
        let (m, w) = Material::from_metallic_roughness("Glow", [1.2; 4], 0.0, 0.5).unwrap();
        let w = w.expect("a warning");
        assert!(w.contains("\"Glow\""), "{w}");
        assert!((m.rho_d + m.rho_s).max_element() <= 1.0 + 1e-6);
        assert!(close(m.rho_d, Rgb::splat(1.152 / 1.192)));
        assert!(close(m.rho_s, Rgb::splat(0.04 / 1.192)));

        let (m, w) = Material::from_phong_extras("Hot", [0.8, 0.4, 0.2], [0.6, 0.1, 0.1], 50.0).unwrap();
        assert!(w.expect("a warning").contains("\"Hot\""));
        // Uniform: k = 1/1.4 on every channel keeps the hue.
        assert!(close(m.rho_d, Rgb::new(0.8, 0.4, 0.2) / 1.4));
        assert!(close(m.rho_s, Rgb::new(0.6, 0.1, 0.1) / 1.4));
        assert_eq!(m.exponent, 50.0);

        // Exactly conserving materials stay silent.
        let (_, w) = Material::from_metallic_roughness("ok", [0.96; 4], 0.0, 0.5).unwrap();
        assert!(w.is_none(), "{w:?}");
        let (_, w) = Material::from_phong_extras("ok", [0.5, 0.5, 0.5], [0.5, 0.5, 0.5], 1.0).unwrap();
        assert!(w.is_none());

        // Exponent clamp warns and names the material.
        let (m, w) = Material::from_phong_extras("Mirror", [0.0; 3], [0.9; 3], 1e9).unwrap();
        assert_eq!(m.exponent, 1e6);
        assert!(w.expect("a warning").contains("\"Mirror\""));
    }

    #[test]
    fn bad_values_are_input_errors_naming_the_material() {
        let bad_phong = [
            ([-0.1, 0.0, 0.0], [0.0; 3], 1.0),
            ([f32::NAN, 0.0, 0.0], [0.0; 3], 1.0),
            ([0.1; 3], [0.0, f32::INFINITY, 0.0], 1.0),
            ([0.1; 3], [0.1; 3], -1.0),
            ([0.1; 3], [0.1; 3], f32::NAN),
            ([0.1; 3], [0.1; 3], f32::INFINITY),
        ];
        for (d, s, n) in bad_phong {
            let e = Material::from_phong_extras("Broken", d, s, n).unwrap_err();
            assert_eq!(e.exit_code(), 2);
            assert!(e.to_string().contains("\"Broken\""), "{e}");
        }
        let bad_mr = [
            ([-1.0, 0.0, 0.0, 1.0], 0.0, 0.5),
            ([f32::NAN, 0.0, 0.0, 1.0], 0.0, 0.5),
            ([0.5; 4], -0.1, 0.5),
            ([0.5; 4], 1.5, 0.5),
            ([0.5; 4], f32::NAN, 0.5),
            ([0.5; 4], 0.5, -0.01),
            ([0.5; 4], 0.5, f32::NAN),
        ];
        for (c, m, r) in bad_mr {
            let e = Material::from_metallic_roughness("Cracked", c, m, r).unwrap_err();
            assert_eq!(e.exit_code(), 2);
            assert!(e.to_string().contains("\"Cracked\""), "{e}");
        }
    }

    #[test]
    fn texels_apply_before_the_mapping() {
        let (m, _) = Material::from_metallic_roughness("mr", [0.8, 0.6, 0.4, 1.0], 0.5, 0.5).unwrap();
        // Texels of 1 are the factors themselves.
        assert_eq!(m.phong_at_texels(Some(Rgb::ONE), Some(Rgb::ONE)), m.phong_at(None));
        // B = 0 makes it a dielectric of the base colour; G = 1 → roughness 0.5 (× factor).
        let p = m.phong_at_texels(Some(Rgb::new(1.0, 0.5, 1.0)), Some(Rgb::new(0.0, 1.0, 0.0)));
        assert!(close(p.rho_d(), Rgb::new(0.8, 0.3, 0.4) * 0.96));
        assert!(close(p.rho_s(), Rgb::splat(0.04)));
        assert!((p.exponent() - 30.0).abs() < 1e-4);
        // B = 1 → metallic 0.5: ρs = mix(0.04, c, 0.5) with c = factor·texel.
        let p = m.phong_at_texels(Some(Rgb::new(0.5, 1.0, 1.0)), Some(Rgb::new(0.0, 0.5, 1.0)));
        assert!(close(p.rho_s(), Rgb::new(0.22, 0.32, 0.22)));
        assert!(close(p.rho_d(), Rgb::new(0.156, 0.204, 0.156)));
        // roughness 0.5 × 0.5 = 0.25: α = 1/16, n = 2·256 − 2.
        assert!((p.exponent() - 510.0).abs() < 1e-2);
        // White texels of a metal-or-dielectric map conserve energy at every texel: no warning.
        let (w, _) = Material::from_metallic_roughness("white", [1.0; 4], 1.0, 1.0).unwrap();
        let p = w.phong_at_texels(None, Some(Rgb::ZERO));
        assert!(close(p.rho_d() + p.rho_s(), Rgb::ONE));
        assert!(w.worst_reflectance(Rgb::ONE, 0.0) <= 1.0 + 1e-6);
        assert!(w.texel_conservation_warning(w.worst_reflectance(Rgb::ONE, 0.0)).is_none());
        // Above 1 (a factor of 1.2) they break it: scaled per texel, and the bound says so.
        let (w, _) = Material::from_metallic_roughness("bright", [1.2; 4], 1.0, 1.0).unwrap();
        let p = w.phong_at_texels(None, Some(Rgb::ZERO));
        assert!((p.rho_d() + p.rho_s()).max_element() <= 1.0 + 1e-6);
        let worst = w.worst_reflectance(Rgb::ONE, 0.0);
        assert!((worst - 1.2).abs() < 1e-5, "{worst}");
        assert!(w.texel_conservation_warning(worst).expect("warns").contains("\"bright\""));
        // An extras.phong material ignores the metallic-roughness texel.
        let (ph, _) = Material::from_phong_extras("ph", [0.5; 3], [0.2; 3], 10.0).unwrap();
        assert_eq!(ph.phong_at_texels(None, Some(Rgb::ZERO)), ph.phong_at(None));
    }

    #[test]
    fn uv_transform_is_offset_rotation_scale() {
        let t = UvTransform::new([0.5, 0.25], std::f32::consts::FRAC_PI_2, [2.0, 3.0]);
        // S: (1, 1) → (2, 3); R(π/2): u' = v, v' = −u → (3, −2); T: → (3.5, −1.75).
        let uv = t.apply(Vec2::ONE);
        assert!((uv - Vec2::new(3.5, -1.75)).length() < 1e-6, "{uv}");
        assert_eq!(UvTransform::new([0.0; 2], 0.0, [1.0; 2]).apply(Vec2::new(0.3, 0.7)), Vec2::new(0.3, 0.7));
        let n = NormalMap { texture: TextureRef::new(0, 0), scale: 0.5 };
        assert!((n.tangent_space(Rgb::new(1.0, 0.5, 1.0)) - Vec3::new(0.5, 0.0, 1.0)).length() < 1e-6);
    }

    #[test]
    fn texture_scales_diffuse_only() {
        let (m, _) = Material::from_phong_extras("tex", [0.6, 0.6, 0.6], [0.3; 3], 10.0).unwrap();
        let p = m.phong_at(Some(Rgb::new(1.0, 0.5, 0.0)));
        assert!(close(p.rho_d(), Rgb::new(0.6, 0.3, 0.0)));
        assert!(close(p.rho_s(), Rgb::splat(0.3)));
        assert_eq!(p.exponent(), 10.0);
        // Out-of-range texels are clamped, so conservation survives.
        let p = m.phong_at(Some(Rgb::new(7.0, f32::NAN, -1.0)));
        assert!(close(p.rho_d(), Rgb::new(0.6, 0.0, 0.0)));
        assert!((p.rho_d() + p.rho_s()).max_element() <= 1.0 + 1e-6);
        // A hand-built, non-conserving Material is still fixed up.
        let wild = Material { rho_d: Rgb::splat(0.9), rho_s: Rgb::splat(0.9), ..Material::default() };
        let p = wild.phong_at(None);
        assert!((p.rho_d() + p.rho_s()).max_element() <= 1.0 + 1e-6);
        assert!(close(m.phong_at(None).rho_d(), m.rho_d));
    }
}
