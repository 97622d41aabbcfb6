//! Materials and the Phong BRDF (temporary minimal version; replaced by the bsdf branch).

use glam::{Vec2, Vec3};

use crate::Rgb;

/// A base-colour texture reference: texture index and texcoord set.
#[derive(Clone, Copy, Debug)]
pub struct TextureRef {
    /// Index into the scene's textures.
    pub texture: usize,
    /// glTF TEXCOORD_n set.
    pub texcoord: u32,
}

/// A Phong material from glTF.
#[derive(Clone, Debug)]
pub struct Material {
    /// Name.
    pub name: String,
    /// Diffuse albedo.
    pub rho_d: Rgb,
    /// Specular albedo.
    pub rho_s: Rgb,
    /// Phong exponent.
    pub exponent: f32,
    /// Optional texture scaling rho_d.
    pub base_color_texture: Option<TextureRef>,
}

impl Material {
    /// Default material.
    pub fn from_metallic_roughness(
        name: &str,
        base: Rgb,
        _metallic: f32,
        _roughness: f32,
    ) -> (Material, Option<String>) {
        (Material { name: name.into(), rho_d: base, rho_s: Rgb::ZERO, exponent: 0.0, base_color_texture: None }, None)
    }
    /// The BRDF at a point.
    pub fn phong_at(&self, _texel: Option<Rgb>) -> Phong {
        Phong { rho_d: self.rho_d }
    }
}

/// Lambertian stand-in.
pub struct Phong {
    rho_d: Rgb,
}

/// A sampled direction.
pub struct BsdfSample {
    /// Direction.
    pub wi: Vec3,
    /// BRDF.
    pub f: Rgb,
    /// Pdf.
    pub pdf: f32,
    /// f cos / pdf.
    pub weight: Rgb,
}

impl Phong {
    /// Eval.
    pub fn eval(&self, wo: Vec3, wi: Vec3) -> Rgb {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return Rgb::ZERO;
        }
        self.rho_d / std::f32::consts::PI
    }
    /// Pdf.
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        wi.z / std::f32::consts::PI
    }
    /// Sample.
    pub fn sample(&self, wo: Vec3, _uc: f32, u: Vec2) -> Option<BsdfSample> {
        if wo.z <= 0.0 {
            return None;
        }
        let r = u.y.sqrt();
        let phi = 2.0 * std::f32::consts::PI * u.x;
        let z = (1.0 - u.y).max(0.0).sqrt();
        let wi = Vec3::new(r * phi.cos(), r * phi.sin(), z);
        let _ = wi;
        let wi =
            Vec3::new((1.0 - u.y).max(0.0).sqrt() * phi.cos(), (1.0 - u.y).max(0.0).sqrt() * phi.sin(), u.y.sqrt());
        let pdf = wi.z / std::f32::consts::PI;
        (pdf > 0.0).then(|| BsdfSample { wi, f: self.rho_d / std::f32::consts::PI, pdf, weight: self.rho_d })
    }
}

impl Material {
    /// Stub.
    pub fn from_phong_extras(
        name: &str,
        d: [f32; 3],
        s: [f32; 3],
        n: f32,
    ) -> Result<(Material, Option<String>), String> {
        Ok((
            Material {
                name: name.into(),
                rho_d: Rgb::from(d),
                rho_s: Rgb::from(s),
                exponent: n,
                base_color_texture: None,
            },
            None,
        ))
    }
}
