//! The walk over a glTF scene's node tree: world transforms, cameras, and each primitive's
//! checked accessors read into a world-space [`Mesh`].

use std::path::Path;

use glam::{Mat3, Mat4, Vec2, Vec3, Vec4};
use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::Mode;

use super::MAX_ELEMENTS;
use crate::bsdf::Material;
use crate::error::{Error, Result};
use crate::scene::{Camera, Mesh, MAX_COORDINATE};

/// What the walk over the node tree gathers.
#[derive(Default)]
pub(super) struct Gathered {
    pub(super) meshes: Vec<Mesh>,
    pub(super) cameras: Vec<(String, Camera)>,
    /// Some primitive has no material (the glTF default material is then appended).
    pub(super) uses_default: bool,
    /// Zero-area triangles dropped.
    pub(super) dropped: usize,
    /// Those of them whose material emits (they would be emitters of no power).
    pub(super) emissive_dropped: usize,
    /// Normal-mapped primitives without TANGENT for which MikkTSpace failed.
    pub(super) tangents_failed: usize,
    /// Nodes that carry a `KHR_lights_punctual` light, in walk order.
    pub(super) lights: Vec<super::lights::LightNode>,
}

/// The file being read, and what every primitive needs of it.
pub(super) struct Loader<'a> {
    pub(super) path: &'a Path,
    pub(super) buffers: &'a [gltf::buffer::Data],
    /// The file's own materials; index `len()` is the default material.
    pub(super) materials: &'a [Material],
    /// The light index each node carries, by node index ([`super::lights::of_nodes`]).
    pub(super) light_of: &'a [Option<usize>],
}

/// A node and its world matrix.
struct Placed<'a> {
    node: gltf::Node<'a>,
    world: Mat4,
}

impl<'a> Placed<'a> {
    /// `node` under a parent whose world matrix is `parent`.
    fn new(node: gltf::Node<'a>, parent: Mat4) -> Self {
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        Placed { node, world }
    }

    /// "node N" or "node N \"name\"".
    fn name(&self) -> String {
        match self.node.name() {
            Some(n) => format!("node {} \"{n}\"", self.node.index()),
            None => format!("node {}", self.node.index()),
        }
    }
}

/// One primitive's name in messages: mesh (index or name) and primitive index.
struct PrimName<'a>(&'a gltf::Mesh<'a>, &'a gltf::Primitive<'a>);

impl std::fmt::Display for PrimName<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.0.name() {
            Some(n) => write!(f, "mesh \"{n}\" primitive {}", self.1.index()),
            None => write!(f, "mesh {} primitive {}", self.0.index(), self.1.index()),
        }
    }
}

impl Loader<'_> {
    /// Visits the scene's node trees depth-first, in file order.
    pub(super) fn walk(&self, scene: &gltf::Scene, node_count: usize) -> Result<Gathered> {
        let mut out = Gathered::default();
        let mut seen = vec![false; node_count];
        let mut stack: Vec<Placed> = scene.nodes().map(|node| Placed::new(node, Mat4::IDENTITY)).collect();
        stack.reverse();
        while let Some(at) = stack.pop() {
            // Also ends cycles, and the exponential blow-up of a node listed many times below another.
            match seen.get_mut(at.node.index()) {
                Some(s) if !*s => *s = true,
                _ => {
                    return Err(Error::file(
                        self.path,
                        format!("{} is reached twice (glTF nodes form trees)", at.name()),
                    ))
                }
            }
            self.node(&at, &mut out)?;
            for node in at.node.children().collect::<Vec<_>>().into_iter().rev() {
                stack.push(Placed::new(node, at.world));
            }
        }
        Ok(out)
    }

    /// The camera and mesh a node carries.
    fn node(&self, at: &Placed, out: &mut Gathered) -> Result<()> {
        if (at.node.camera().is_some() || at.node.mesh().is_some()) && !at.world.is_finite() {
            return Err(Error::file(self.path, format!("{} has a non-finite transform", at.name())));
        }
        if let Some(cam) = at.node.camera() {
            out.cameras.extend(self.camera(at, &cam)?);
        }
        if let Some(light) = self.light_of.get(at.node.index()).copied().flatten() {
            out.lights.push(super::lights::LightNode { light, world: at.world, node: at.name() });
        }
        if let Some(mesh) = at.node.mesh() {
            for prim in mesh.primitives() {
                self.primitive(&mesh, &prim, at, out)?;
            }
        }
        Ok(())
    }

    /// A perspective or orthographic camera. An orthographic one keeps `ymag` as its half-height;
    /// its half-width follows the image's aspect ratio (as yfov does), so `xmag` is not read.
    fn camera(&self, at: &Placed, cam: &gltf::Camera) -> Result<Option<(String, Camera)>> {
        let fail =
            |what: String| Err(Error::file(self.path, format!("{} (camera {}): {what}", at.name(), cam.index())));
        let (yfov, ortho) = match cam.projection() {
            gltf::camera::Projection::Perspective(p) => {
                let yfov = p.yfov();
                if !(yfov > 0.0 && yfov < std::f32::consts::PI) {
                    return fail(format!("yfov {yfov} is not in (0, π)"));
                }
                (yfov, None)
            }
            gltf::camera::Projection::Orthographic(o) => {
                let ymag = o.ymag().abs();
                if !(ymag.is_normal() && ymag <= MAX_COORDINATE) {
                    return fail(format!("orthographic ymag {} is not a finite non-zero size", o.ymag()));
                }
                (40f32.to_radians(), Some(ymag))
            }
        };
        let det = Mat3::from_mat4(at.world).determinant();
        if !det.is_normal() {
            return fail("the camera's transform is singular (a zero scale?), so it has no viewing frame".into());
        }
        let camera = Camera { ortho, ..Camera::from_world(&at.world, yfov) };
        if camera.position.abs().max_element() > MAX_COORDINATE {
            return fail(format!("position {} is beyond ±{MAX_COORDINATE:e}", camera.position));
        }
        let name =
            at.node.name().or(cam.name()).map(str::to_owned).unwrap_or_else(|| format!("node {}", at.node.index()));
        Ok(Some((name, camera)))
    }

    /// Checks one accessor before the gltf reader reads it: its type, its count, and that its
    /// data lies inside its buffer view and buffer (the reader would otherwise return nothing,
    /// or index past them). `label` names it in messages.
    fn accessor(
        &self,
        prim: &PrimName,
        label: &str,
        a: &gltf::Accessor,
        kind: (Dimensions, &[DataType]),
    ) -> Result<()> {
        let fail = |what: String| Err(Error::file(self.path, format!("{prim}: {label}: {what}")));
        let (dims, types) = kind;
        if a.dimensions() != dims || !types.contains(&a.data_type()) {
            return fail(format!("is {:?} of {:?}, expected {dims:?} of {types:?}", a.dimensions(), a.data_type()));
        }
        let count = a.count();
        if count == 0 || count > MAX_ELEMENTS {
            return fail(format!("count {count} is not in 1..={MAX_ELEMENTS}"));
        }
        if let Some(view) = a.view() {
            self.view_holds(&view, a.offset(), count, a.size()).or_else(fail)?;
        }
        // The reader computes `count - 1` for the sparse part too: a count of 0 panics with
        // overflow checks and reads nothing without them.
        if let Some(sparse) = a.sparse() {
            let n = sparse.count();
            if n == 0 || n > count {
                return fail(format!("sparse count {n} is not in 1..={count}"));
            }
            let (indices, values) = (sparse.indices(), sparse.values());
            self.view_holds(&indices.view(), indices.offset(), n, indices.index_type().size())
                .or_else(|what| fail(format!("sparse indices: {what}")))?;
            self.view_holds(&values.view(), values.offset(), n, a.size())
                .or_else(|what| fail(format!("sparse values: {what}")))?;
        }
        Ok(())
    }

    /// Ok when `count` elements of `size` bytes from `offset` lie inside `view` and the view
    /// inside its buffer; else what runs past which end.
    fn view_holds(
        &self,
        view: &gltf::buffer::View,
        offset: usize,
        count: usize,
        size: usize,
    ) -> std::result::Result<(), String> {
        let stride = view.stride().unwrap_or(size);
        // The reader only debug-asserts this (a panic in a test build, overlapping reads without).
        if stride < size {
            return Err(format!(
                "buffer view {} has byte stride {stride}, less than the element size {size}",
                view.index()
            ));
        }
        let end = stride.checked_mul(count - 1).and_then(|n| n.checked_add(offset)).and_then(|n| n.checked_add(size));
        if end.is_none_or(|e| e > view.length()) {
            return Err(format!("{count} elements run past the end of buffer view {}", view.index()));
        }
        let have = self.buffers.get(view.buffer().index()).map_or(0, |b| b.len());
        if view.offset().checked_add(view.length()).is_none_or(|e| e > have) {
            return Err(format!("buffer view {} runs past the end of buffer {}", view.index(), view.buffer().index()));
        }
        Ok(())
    }

    /// The label ("NORMAL (accessor 3)") of a primitive's attribute after checking its accessor,
    /// or None when the primitive has no such attribute.
    fn attribute(
        &self,
        name: &PrimName,
        semantic: gltf::Semantic,
        kind: (Dimensions, &[DataType]),
    ) -> Result<Option<String>> {
        let Some(a) = name.1.get(&semantic) else { return Ok(None) };
        let label = format!("{} (accessor {})", semantic.to_string(), a.index());
        self.accessor(name, &label, &a, kind)?;
        Ok(Some(label))
    }

    /// One primitive in world space, validated; its zero-area triangles are dropped and counted.
    fn primitive(&self, mesh: &gltf::Mesh, prim: &gltf::Primitive, at: &Placed, out: &mut Gathered) -> Result<()> {
        let name = PrimName(mesh, prim);
        if prim.mode() != Mode::Triangles {
            let what = format!("{name}: primitive mode {:?} is not supported (only TRIANGLES)", prim.mode());
            return Err(Error::file(self.path, what));
        }
        let material = match prim.material().index() {
            Some(i) => i as u32,
            None => {
                out.uses_default = true;
                self.materials.len() as u32
            }
        };
        let positions = self.positions(&name, at)?;
        let (indices, dropped) = self.triangles(&name, at, &positions)?;
        out.dropped += dropped;
        let normals = self.normals(&name, at, positions.len())?;
        let mat = self.materials.get(material as usize);
        if mat.is_some_and(|m| m.emission != crate::Rgb::ZERO) {
            out.emissive_dropped += dropped;
        }
        let normal_map = mat.and_then(|m| m.normal_map);
        let mut tangents = None;
        if let Some(label) = self.attribute(&name, gltf::Semantic::Tangents, (Dimensions::Vec4, &[DataType::F32]))? {
            // A non-finite one marks a corrupt file even where no normal map reads it.
            let raw: Vec<[f32; 4]> = self.reader(prim).read_tangents().into_iter().flatten().collect();
            finite(self.path, &name, &label, raw.iter().copied())?;
            if normal_map.is_some() {
                tangents = Some(self.tangents(&name, &label, at, raw, positions.len())?);
            }
        }
        // Only the UV sets some texture reads are kept.
        let sets = mat.map_or([false; 2], |m| {
            let mut s = [false; 2];
            for t in m.sampled_textures() {
                if let Some(x) = s.get_mut(t.tex_coord as usize) {
                    *x = true;
                }
            }
            s
        });
        let mut uv = [None, None];
        for (k, want) in sets.iter().enumerate() {
            if *want {
                uv[k] = Some(self.uvs(&name, k as u32, positions.len())?);
            }
        }
        if !indices.is_empty() {
            let [uvs, uvs1] = uv;
            let mut mesh = Mesh { uvs, uvs1, tangents, ..Mesh::new(positions, indices, normals, material) };
            if let (Some(nm), None) = (normal_map, &mesh.tangents) {
                if !crate::scene::tangents::generate(&mut mesh, nm.texture.tex_coord) {
                    out.tangents_failed += 1;
                }
            }
            out.meshes.push(mesh);
        }
        Ok(())
    }

    /// TANGENT in world space: xyz through the node's matrix (normalised), w (the bitangent's
    /// sign) negated by a mirroring transform, which reverses the frame's handedness.
    fn tangents(&self, name: &PrimName, label: &str, at: &Placed, raw: Vec<[f32; 4]>, n: usize) -> Result<Vec<Vec4>> {
        if raw.len() != n {
            return Err(Error::file(self.path, format!("{name}: {label}: {} tangents for {n} positions", raw.len())));
        }
        let m = Mat3::from_mat4(at.world);
        let sign = if m.determinant() < 0.0 { -1.0 } else { 1.0 };
        Ok(raw
            .into_iter()
            .map(|t| {
                let w = if t[3] < 0.0 { -sign } else { sign };
                (m * Vec3::new(t[0], t[1], t[2])).normalize_or_zero().extend(w)
            })
            .collect())
    }

    /// A reader of the primitive's accessors over the file's buffers.
    fn reader<'s>(
        &'s self,
        prim: &'s gltf::Primitive<'s>,
    ) -> gltf::mesh::Reader<'s, 's, impl Clone + Fn(gltf::Buffer<'s>) -> Option<&'s [u8]>> {
        prim.reader(|b| self.buffers.get(b.index()).map(|d| &d.0[..]))
    }

    /// POSITION, finite, placed in the world, within ±[`MAX_COORDINATE`].
    fn positions(&self, name: &PrimName, at: &Placed) -> Result<Vec<Vec3>> {
        let Some(label) = self.attribute(name, gltf::Semantic::Positions, (Dimensions::Vec3, &[DataType::F32]))? else {
            return Err(Error::file(self.path, format!("{name}: has no POSITION attribute")));
        };
        let raw: Vec<[f32; 3]> = self.reader(name.1).read_positions().into_iter().flatten().collect();
        finite(self.path, name, &label, raw.iter().copied())?;
        let positions: Vec<Vec3> = raw.into_iter().map(|p| at.world.transform_point3(Vec3::from(p))).collect();
        match positions.iter().find(|p| !p.abs().cmple(Vec3::splat(MAX_COORDINATE)).all()) {
            Some(p) => Err(Error::file(
                self.path,
                format!("{name}: {label}: under {} a vertex lands at {p}, beyond ±{MAX_COORDINATE:e}", at.name()),
            )),
            None => Ok(positions),
        }
    }

    /// The triangles (indices checked against the vertex count), counter-clockwise in the world,
    /// without the zero-area ones, whose number is returned too.
    fn triangles(&self, name: &PrimName, at: &Placed, positions: &[Vec3]) -> Result<(Vec<[u32; 3]>, usize)> {
        let n = positions.len();
        let fail = |what: String| Err(Error::file(self.path, format!("{name}: {what}")));
        let flat: Vec<u32> = match name.1.indices() {
            Some(a) => {
                let label = format!("indices (accessor {})", a.index());
                self.accessor(name, &label, &a, (Dimensions::Scalar, &[DataType::U8, DataType::U16, DataType::U32]))?;
                self.reader(name.1).read_indices().map(|ix| ix.into_u32().collect()).unwrap_or_default()
            }
            None => (0..n as u32).collect(),
        };
        if !flat.len().is_multiple_of(3) {
            return fail(format!("{} indices is not a multiple of 3", flat.len()));
        }
        if let Some(bad) = flat.iter().find(|&&i| i as usize >= n) {
            return fail(format!("index {bad} is out of range ({n} vertices)"));
        }
        // A mirroring transform turns counter-clockwise faces clockwise: swap two corners so that
        // the geometric normal keeps pointing outward, as the glTF spec asks.
        let mirrored = Mat3::from_mat4(at.world).determinant() < 0.0;
        let mut indices = Vec::with_capacity(flat.len() / 3);
        for c in flat.chunks_exact(3) {
            let tri = if mirrored { [c[0], c[2], c[1]] } else { [c[0], c[1], c[2]] };
            let [a, b, c] = tri.map(|i| positions[i as usize]);
            // Finite: every corner is within ±MAX_COORDINATE, so the product is below 1e25.
            if (b - a).cross(c - a) != Vec3::ZERO {
                indices.push(tri);
            }
        }
        let dropped = flat.len() / 3 - indices.len();
        Ok((indices, dropped))
    }

    /// The file's normals in world space, if it has them and the transform has an inverse; a
    /// singular transform flattens the mesh into a plane, whose geometric normals are exact.
    fn normals(&self, name: &PrimName, at: &Placed, n: usize) -> Result<Option<Vec<Vec3>>> {
        let Some(label) = self.attribute(name, gltf::Semantic::Normals, (Dimensions::Vec3, &[DataType::F32]))? else {
            return Ok(None);
        };
        let raw: Vec<[f32; 3]> = self.reader(name.1).read_normals().into_iter().flatten().collect();
        finite(self.path, name, &label, raw.iter().copied())?;
        if raw.len() != n {
            return Err(Error::file(self.path, format!("{name}: {label}: {} normals for {n} positions", raw.len())));
        }
        let normal_matrix = Mat3::from_mat4(at.world).inverse().transpose();
        if !normal_matrix.is_finite() {
            return Ok(None);
        }
        Ok(Some(raw.into_iter().map(|q| (normal_matrix * Vec3::from(q)).normalize_or_zero()).collect()))
    }

    /// TEXCOORD_`set`, which the primitive's material samples.
    fn uvs(&self, name: &PrimName, set: u32, n: usize) -> Result<Vec<Vec2>> {
        let kind = (Dimensions::Vec2, &[DataType::F32, DataType::U8, DataType::U16][..]);
        let Some(label) = self.attribute(name, gltf::Semantic::TexCoords(set), kind)? else {
            return Err(Error::file(self.path, format!("{name}: material needs TEXCOORD_{set}, which is missing")));
        };
        let uvs: Vec<[f32; 2]> =
            self.reader(name.1).read_tex_coords(set).map(|t| t.into_f32().collect()).unwrap_or_default();
        finite(self.path, name, &label, uvs.iter().copied())?;
        if uvs.len() != n {
            return Err(Error::file(
                self.path,
                format!("{name}: {label}: {} texture coordinates for {n} positions", uvs.len()),
            ));
        }
        Ok(uvs.into_iter().map(Vec2::from).collect())
    }
}

/// Input error naming the first non-finite element of an attribute.
fn finite<const N: usize>(
    path: &Path,
    name: &PrimName,
    label: &str,
    values: impl IntoIterator<Item = [f32; N]>,
) -> Result<()> {
    match values.into_iter().enumerate().find(|(_, v)| !v.iter().all(|c| c.is_finite())) {
        Some((i, v)) => Err(Error::file(path, format!("{name}: {label}: element {i} is not finite ({v:?})"))),
        None => Ok(()),
    }
}
