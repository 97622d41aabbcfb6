//! Surface reflection: the physically plausible Phong BRDF ([`Phong`]), materials mapped from glTF
//! ([`Material`], SPEC section 4) and base-colour textures ([`Texture`]).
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
pub use texture::{Texture, Wrap};

use crate::error::{Error, Result};
use crate::Rgb;

/// The dielectric specular reflectance of the metallic-roughness model: ρs = mix(0.04, c, m).
pub const DIELECTRIC_F0: f32 = 0.04;

/// A warning is raised only when ρd + ρs exceeds 1 by more than this, so that f32 rounding of an
/// exactly conserving material (e.g. baseColor 0.96, metallic 0) stays silent; it is still scaled.
const CONSERVATION_SLACK: f32 = 1e-4;

/// Which texture a material reads and through which UV set: glTF `textures[index]`,
/// `TEXCOORD_<tex_coord>`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TextureRef {
    /// Index into the glTF document's `textures` array.
    pub index: usize,
    /// The texture-coordinate set (`TEXCOORD_n`) the lookup uses.
    pub tex_coord: u32,
}

/// A surface material: Phong parameters with ρd + ρs ≤ 1 per channel, 0 ≤ n ≤ 10⁶, and an optional
/// base-colour texture that multiplies ρd.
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
    /// glTF `baseColorTexture`, which scales ρd (texels are linear after sRGB decoding).
    pub base_color_texture: Option<TextureRef>,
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
        }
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

    /// From pbrMetallicRoughness: ρd = c·(1 − m), ρs = mix(0.04, c, m), n = 2/α² − 2 with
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
        let rho_d = c * (1.0 - metallic);
        let rho_s = Rgb::splat(DIELECTRIC_F0).lerp(c, metallic);
        Ok(Self::finish(name, rho_d, rho_s, roughness_to_exponent(roughness), None))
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
        let mat = Material { name: name.to_string(), rho_d: d, rho_s: s, exponent, base_color_texture: None };
        (mat, warning)
    }

    /// The same material reading `tex` as its base-colour texture.
    pub fn with_base_color_texture(mut self, tex: Option<TextureRef>) -> Self {
        self.base_color_texture = tex;
        self
    }

    /// The BRDF at a shading point: ρd·texel (texel clamped to [0, 1], NaN → 0; `None` = 1), ρs,
    /// n, rescaled if needed so ρd + ρs ≤ 1 still holds.
    pub fn phong_at(&self, texel_color: Option<Rgb>) -> Phong {
        let rho_d = match texel_color {
            Some(t) => {
                // f32::clamp would keep a NaN; a NaN texel reads as black.
                let fix = |x: f32| if x.is_nan() { 0.0 } else { x.clamp(0.0, 1.0) };
                self.rho_d * Rgb::new(fix(t.x), fix(t.y), fix(t.z))
            }
            None => self.rho_d,
        };
        // A texel ≤ 1 cannot break conservation, but a hand-built Material might have.
        let (d, s, _) = conserve(rho_d, self.rho_s);
        Phong::new(d, s, self.exponent)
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
        // Dielectric: ρd = c, ρs = 0.04, roughness 1 → n = 0.
        let (m, w) = Material::from_metallic_roughness("plastic", [0.5, 0.25, 0.1, 1.0], 0.0, 1.0).unwrap();
        assert!(close(m.rho_d, Rgb::new(0.5, 0.25, 0.1)));
        assert!(close(m.rho_s, Rgb::splat(0.04)));
        assert_eq!(m.exponent, 0.0);
        assert!(w.is_none());
        // Metal: ρd = 0, ρs = c, roughness 0 → n clamped to 1e6.
        let (m, w) = Material::from_metallic_roughness("gold", [1.0, 0.78, 0.34, 0.5], 1.0, 0.0).unwrap();
        assert!(close(m.rho_d, Rgb::ZERO));
        assert!(close(m.rho_s, Rgb::new(1.0, 0.78, 0.34)));
        assert_eq!(m.exponent, 1e6);
        assert!(w.is_none());
        // Half metal, roughness 0.5: α = 0.25, n = 2/0.0625 − 2 = 30.
        let (m, _) = Material::from_metallic_roughness("half", [0.6, 0.6, 0.6, 1.0], 0.5, 0.5).unwrap();
        assert!(close(m.rho_d, Rgb::splat(0.3)));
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
        // White dielectric: ρd + ρs = 1.04 → uniform scale 1/1.04.
        let (m, w) = Material::from_metallic_roughness("Snow", [1.0; 4], 0.0, 0.5).unwrap();
        let w = w.expect("a warning");
        assert!(w.contains("\"Snow\""), "{w}");
        assert!((m.rho_d + m.rho_s).max_element() <= 1.0 + 1e-6);
        assert!(close(m.rho_d, Rgb::splat(1.0 / 1.04)));
        assert!(close(m.rho_s, Rgb::splat(0.04 / 1.04)));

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
