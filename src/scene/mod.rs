//! What a render needs of a glTF file: world-space triangle meshes, materials, one camera, and the
//! environment the file names. Nothing else is kept: a UV set only where a texture reads it,
//! tangents only where the material has a normal map.

pub mod alpha;
mod camera;
mod gltf;
pub mod lights;
pub mod procedural;
pub mod tangents;

use std::path::{Path, PathBuf};

use glam::{Vec2, Vec3, Vec4};

pub use self::alpha::Cutout;
pub use self::camera::Camera;
pub use self::lights::{Punctual, PunctualLight};
use crate::bsdf::Material;
use crate::error::Result;

/// The largest coordinate a vertex or a glTF camera may have in world space (file units, metres
/// in glTF); beyond it a scene is refused at load.
///
/// Why 10¹²: the shared ray–triangle test computes t as a triple product of three lengths, each
/// at most the box diagonal 2√3·L for a ray starting inside the box, so (2√3·L)³ ≈ 42·L³ must
/// stay below f32's 3.4·10³⁸: L ≤ 2·10¹². Embree refuses (Debian's build aborts on) ray origins
/// beyond ±1.844·10¹⁸, six orders of magnitude further out, which leaves room for the framing
/// camera's distance (up to 7·10⁸ radii at the most extreme aspect ratio, checked in
/// [`Scene::camera`]). 10¹² m is seven times the Earth–Sun distance; f32 has 10⁵-m steps there.
pub const MAX_COORDINATE: f32 = 1e12;

/// Embree's `FLT_LARGE`: the largest ray origin or direction component it accepts. It lives with
/// the scene's own limits because a scene places its framing camera within it ([`Scene::camera`]);
/// `accel`, which builds from scenes, re-exports it and refuses rays beyond it.
pub const RAY_LIMIT: f32 = 1.844e18;

/// One glTF primitive, transformed to world space.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    /// Vertex positions. [`Mesh::new`] leaves one initialised element past `len()` in the
    /// allocation, because Embree reads the last vertex with a 16-byte load.
    pub positions: Vec<Vec3>,
    /// Counter-clockwise triangles (indices into `positions`).
    pub indices: Vec<[u32; 3]>,
    /// Unit shading normals, one per vertex, when the file has them.
    pub normals: Option<Vec<Vec3>>,
    /// Texture coordinates `TEXCOORD_0`, kept only when a texture of the material reads them.
    pub uvs: Option<Vec<Vec2>>,
    /// `TEXCOORD_1`, likewise.
    pub uvs1: Option<Vec<Vec2>>,
    /// World-space unit tangents (xyz) and bitangent signs (w = ±1, B = w·(N × T)), one per
    /// vertex, kept only when the material has a normal map (from `TANGENT` or MikkTSpace).
    pub tangents: Option<Vec<Vec4>>,
    /// Index into [`Scene::materials`].
    pub material: u32,
}

impl Mesh {
    /// A mesh; pads the positions' allocation for Embree (see [`Mesh::positions`]).
    pub fn new(positions: Vec<Vec3>, indices: Vec<[u32; 3]>, normals: Option<Vec<Vec3>>, material: u32) -> Self {
        Mesh { positions: padded(positions), indices, normals, uvs: None, uvs1: None, tangents: None, material }
    }

    /// The three corners of triangle `i`.
    #[inline]
    pub fn triangle(&self, i: usize) -> [Vec3; 3] {
        let [a, b, c] = self.indices[i];
        [self.positions[a as usize], self.positions[b as usize], self.positions[c as usize]]
    }

    /// The point (1 − u − v)·p0 + u·p1 + v·p2 of triangle `prim` at barycentrics (u, v).
    #[inline]
    pub fn point(&self, prim: usize, u: f32, v: f32) -> Vec3 {
        let [a, b, c] = self.triangle(prim);
        let w = 1.0 - u - v;
        a * w + b * u + c * v
    }

    /// The vertex normals of triangle `prim` interpolated at (u, v) and normalised (the zero
    /// vector where they cancel); None for a mesh without normals.
    #[inline]
    pub fn normal_at(&self, prim: usize, u: f32, v: f32) -> Option<Vec3> {
        let n = self.normals.as_ref()?;
        let [i0, i1, i2] = self.indices[prim];
        let w = 1.0 - u - v;
        Some((n[i0 as usize] * w + n[i1 as usize] * u + n[i2 as usize] * v).normalize_or_zero())
    }

    /// The texture coordinates of triangle `prim` interpolated at (u, v); None without UVs.
    #[inline]
    pub fn uv_at(&self, prim: usize, u: f32, v: f32) -> Option<Vec2> {
        let uv = self.uvs.as_ref()?;
        let [i0, i1, i2] = self.indices[prim];
        let w = 1.0 - u - v;
        Some(uv[i0 as usize] * w + uv[i1 as usize] * u + uv[i2 as usize] * v)
    }

    /// The coordinates of UV set `set` (0 or 1) interpolated at (u, v); None where the mesh
    /// does not keep that set.
    #[inline]
    pub fn uv_set_at(&self, set: u32, prim: usize, u: f32, v: f32) -> Option<Vec2> {
        let uv = match set {
            0 => self.uvs.as_ref()?,
            1 => self.uvs1.as_ref()?,
            _ => return None,
        };
        let [i0, i1, i2] = self.indices[prim];
        let w = 1.0 - u - v;
        Some(uv[i0 as usize] * w + uv[i1 as usize] * u + uv[i2 as usize] * v)
    }

    /// The tangents interpolated at (u, v) (not normalised) and the bitangent sign of the
    /// triangle's first corner; None without tangents.
    #[inline]
    pub fn tangent_at(&self, prim: usize, u: f32, v: f32) -> Option<(Vec3, f32)> {
        let t = self.tangents.as_ref()?;
        let [i0, i1, i2] = self.indices[prim];
        let w = 1.0 - u - v;
        let (a, b, c) = (t[i0 as usize], t[i1 as usize], t[i2 as usize]);
        let sign = if a.w < 0.0 { -1.0 } else { 1.0 };
        Some((a.truncate() * w + b.truncate() * u + c.truncate() * v, sign))
    }

    /// The positions for a backend that reads them in place, if their allocation still has the
    /// spare element of [`Mesh::new`] (a clone or a hand-built mesh may not).
    pub fn padded_positions(&self) -> Option<&[Vec3]> {
        (self.positions.capacity() > self.positions.len()).then_some(self.positions.as_slice())
    }

    /// Bytes of the arrays this mesh keeps.
    pub fn memory_bytes(&self) -> usize {
        std::mem::size_of_val(self.positions.as_slice())
            + std::mem::size_of_val(self.indices.as_slice())
            + self.normals.as_ref().map_or(0, |n| std::mem::size_of_val(n.as_slice()))
            + self.uvs.as_ref().map_or(0, |n| std::mem::size_of_val(n.as_slice()))
            + self.uvs1.as_ref().map_or(0, |n| std::mem::size_of_val(n.as_slice()))
            + self.tangents.as_ref().map_or(0, |n| std::mem::size_of_val(n.as_slice()))
    }
}

/// `positions` with one initialised spare element allocated past the end (see [`Mesh::positions`]).
pub fn padded(mut positions: Vec<Vec3>) -> Vec<Vec3> {
    positions.reserve_exact(1);
    positions.push(Vec3::ZERO);
    positions.pop();
    positions
}

/// Where the glTF root's `extras.environment` points (the uri already resolved against the file).
#[derive(Clone, Debug, PartialEq)]
pub struct EnvironmentRef {
    /// The map file.
    pub path: PathBuf,
    /// How the map covers the sphere.
    pub mapping: Option<crate::env::Mapping>,
    /// Radiance scale.
    pub scale: Option<f32>,
    /// Rotation about +Y in degrees.
    pub rotate_deg: Option<f32>,
}

/// What a scene holds that embrace does not render, for warnings and `info`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Features {
    /// glTF features the file uses that embrace does not model, each named once.
    pub unmodelled: Vec<String>,
    /// Things ignored by design, said once (e.g. occlusion textures).
    pub notes: Vec<String>,
    /// `KHR_lights_punctual` lights the file defines (those its default scene's nodes place are
    /// [`Scene::lights`]).
    pub punctual_lights: usize,
    /// Zero-area triangles dropped whose material emits (counted for `info`).
    pub emissive_zero_area: usize,
}

/// A loaded scene.
#[derive(Debug)]
pub struct Scene {
    /// The file it came from.
    pub path: PathBuf,
    /// Triangle meshes in world space, one per glTF primitive instance.
    pub meshes: Vec<Mesh>,
    /// Materials; the last one is the glTF default material when any primitive lacks one.
    pub materials: Vec<Material>,
    /// Textures the materials sample ([`crate::bsdf::TextureRef::index`]).
    pub textures: Vec<crate::bsdf::texture::Texture>,
    /// Cut-outs by material index (alphaMode MASK or BLEND); empty when every material is opaque.
    pub cutouts: Vec<Option<Cutout>>,
    /// Cameras found in the default scene, in node order, as (node name, camera).
    pub cameras: Vec<(String, Camera)>,
    /// World bounding box (min, max).
    pub bounds: (Vec3, Vec3),
    /// The environment named in the file, if any.
    pub environment: Option<EnvironmentRef>,
    /// `KHR_lights_punctual` lights placed by the default scene's nodes.
    pub lights: Vec<PunctualLight>,
    /// Warnings met while loading (e.g. energy conservation), for the user.
    pub warnings: Vec<String>,
    /// Unmodelled features and notes (also in `warnings` where they change the image).
    pub features: Features,
}

impl Scene {
    /// Loads a `.gltf` or `.glb` file (SPEC section 2 conventions).
    pub fn load(path: &Path) -> Result<Scene> {
        gltf::load(path)
    }

    /// Triangles whose material emits (an emissive factor or texture), and how many materials do.
    pub fn emissive_triangles(&self) -> (usize, usize) {
        let emits = |m: &Material| m.emission != crate::Rgb::ZERO;
        let triangles = self
            .meshes
            .iter()
            .filter(|m| self.materials.get(m.material as usize).is_some_and(emits))
            .map(|m| m.indices.len())
            .sum();
        (triangles, self.materials.iter().filter(|m| emits(m)).count())
    }

    /// Emissive triangles of zero area, which were dropped at load (they emit no power).
    pub fn emissive_zero_area(&self) -> usize {
        self.features.emissive_zero_area
    }

    /// Whether the scene brings its own light: an emissive triangle or a punctual light (then,
    /// with no map named, its environment is black: SPEC section 3).
    pub fn has_lights(&self) -> bool {
        !self.lights.is_empty() || self.emissive_triangles().0 > 0
    }

    /// Multiplies every punctual light's intensity by `s` (`--light-scale`).
    pub fn scale_punctual_lights(&mut self, s: f32) {
        if s != 1.0 {
            for l in &mut self.lights {
                l.light = l.light.scaled(s);
            }
        }
    }

    /// Total triangle count.
    pub fn triangle_count(&self) -> usize {
        self.meshes.iter().map(|m| m.indices.len()).sum()
    }

    /// Centre and radius of the bounding sphere of the bounding box.
    pub fn bounding_sphere(&self) -> (Vec3, f32) {
        let (lo, hi) = self.bounds;
        ((lo + hi) * 0.5, (hi - lo).length() * 0.5)
    }

    /// The camera to render with: `index` into [`Scene::cameras`], else the first, else a framing
    /// of the bounding sphere from a three-quarter view above (SPEC section 2).
    pub fn camera(&self, index: Option<usize>, aspect: f32) -> Result<Camera> {
        self.view(index, aspect, None)
    }

    /// [`Scene::camera`] with its vertical field of view replaced by `yfov` (radians) where given
    /// (an orthographic camera has none to replace: an input error).
    pub fn view(&self, index: Option<usize>, aspect: f32, yfov: Option<f32>) -> Result<Camera> {
        let file = |what: String| crate::error::Error::file(&self.path, what);
        let chosen = match index {
            Some(i) => Some(
                self.cameras
                    .get(i)
                    .map(|c| c.1)
                    .ok_or_else(|| file(format!("--camera {i}: the scene has {} camera(s)", self.cameras.len())))?,
            ),
            None => self.cameras.first().map(|c| c.1),
        };
        if let Some(c) = chosen {
            return match (yfov, c.ortho) {
                (None, _) => Ok(c),
                (Some(_), Some(_)) => Err(file("--fov: the scene's camera is orthographic (it has no field of view); use --eye/--target for a perspective view".into())),
                (Some(yfov), None) => Ok(Camera { yfov, ..c }),
            };
        }
        let (c, r) = self.bounding_sphere();
        let cam = Camera::framing(c, r, aspect, yfov.unwrap_or(40f32.to_radians()));
        // Only at an absurd aspect ratio (a 1×10⁸ image of a 10¹² scene) or field of view.
        if !cam.position.abs().cmple(Vec3::splat(RAY_LIMIT)).all() {
            return Err(file(format!(
                "too large to frame at aspect ratio {aspect} (the camera would sit at {})",
                cam.position
            )));
        }
        Ok(cam)
    }

    /// Bytes of scene memory: vertex, index, normal, UV and tangent arrays, materials, textures.
    pub fn memory_bytes(&self) -> usize {
        self.meshes.iter().map(Mesh::memory_bytes).sum::<usize>()
            + self.meshes.len() * std::mem::size_of::<Mesh>()
            + self.materials.len() * std::mem::size_of::<Material>()
            + self.textures.iter().map(|t| t.memory_bytes()).sum::<usize>()
    }

    /// How far a ray leaving a surface starts off it, along the normal: 5·10⁻⁵ of the bounding
    /// radius (at least 10⁻³), so that it does not hit its own triangle again.
    pub fn ray_offset(&self) -> f32 {
        5e-5 * self.bounding_sphere().1.max(1e-3)
    }
}
