//! Tangents for normal maps where a file has no `TANGENT` attribute: MikkTSpace (the convention
//! normal maps are baked in, and the one glTF 2.0 names), computed on the world-space mesh.
//!
//! MikkTSpace gives each triangle corner its own tangent; a vertex whose corners disagree (a UV
//! seam, a mirrored UV island) is split into one vertex per distinct tangent, so the mesh keeps
//! one tangent per vertex and the triangles that meet at a seam keep their own frames.

use std::collections::HashMap;

use glam::{Vec2, Vec3, Vec4};

use super::Mesh;

/// The mesh as MikkTSpace reads it: world positions, normals (or the face's own), one UV set.
struct Input<'a> {
    mesh: &'a Mesh,
    uvs: &'a [Vec2],
    /// Tangent (xyz) and bitangent sign (w) of each corner, three per triangle.
    corners: Vec<[f32; 4]>,
}

impl Input<'_> {
    fn vertex(&self, face: usize, vert: usize) -> usize {
        self.mesh.indices[face][vert] as usize
    }
}

impl mikktspace::Geometry for Input<'_> {
    fn num_faces(&self) -> usize {
        self.mesh.indices.len()
    }

    fn num_vertices_of_face(&self, _face: usize) -> usize {
        3
    }

    fn position(&self, face: usize, vert: usize) -> [f32; 3] {
        self.mesh.positions[self.vertex(face, vert)].to_array()
    }

    fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
        match &self.mesh.normals {
            Some(n) => n[self.vertex(face, vert)].to_array(),
            None => {
                let [a, b, c] = self.mesh.triangle(face);
                (b - a).cross(c - a).normalize_or_zero().to_array()
            }
        }
    }

    fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
        self.uvs[self.vertex(face, vert)].to_array()
    }

    fn set_tangent_encoded(&mut self, tangent: [f32; 4], face: usize, vert: usize) {
        self.corners[face * 3 + vert] = tangent;
    }
}

/// Generates MikkTSpace tangents for `mesh` from the UV set `set` (0 or 1), splitting vertices
/// whose corners get different tangents (every per-vertex array is extended alike). Returns
/// false, leaving the mesh as it was, when the UV set is missing or MikkTSpace gives up.
pub(super) fn generate(mesh: &mut Mesh, set: u32) -> bool {
    let uvs = match set {
        0 => mesh.uvs.as_deref(),
        _ => mesh.uvs1.as_deref(),
    };
    let Some(uvs) = uvs else { return false };
    let mut input = Input { mesh, uvs, corners: vec![[0.0; 4]; mesh.indices.len() * 3] };
    if !mikktspace::generate_tangents(&mut input) {
        return false;
    }
    let corners = input.corners;
    let n = mesh.positions.len();
    let mut tangents = vec![Vec4::ZERO; n];
    let mut assigned = vec![false; n];
    // (original vertex, tangent bits) → the vertex that carries that tangent.
    let mut split: HashMap<(u32, [u32; 4]), u32> = HashMap::new();
    let mut positions = std::mem::take(&mut mesh.positions);
    for (k, tangent) in corners.iter().enumerate() {
        let (face, vert) = (k / 3, k % 3);
        let v = mesh.indices[face][vert];
        let t = Vec4::from_array(*tangent);
        if !assigned[v as usize] {
            assigned[v as usize] = true;
            tangents[v as usize] = t;
            split.insert((v, tangent.map(f32::to_bits)), v);
            continue;
        }
        let new = *split.entry((v, tangent.map(f32::to_bits))).or_insert_with(|| {
            let new = positions.len() as u32;
            positions.push(positions[v as usize]);
            tangents.push(t);
            for a in [mesh.normals.as_mut()].into_iter().flatten() {
                a.push(a[v as usize]);
            }
            for a in [mesh.uvs.as_mut(), mesh.uvs1.as_mut()].into_iter().flatten() {
                a.push(a[v as usize]);
            }
            new
        });
        mesh.indices[face][vert] = new;
    }
    mesh.positions = super::padded(positions);
    mesh.tangents = Some(tangents);
    true
}

/// The unit tangent T of a shading frame about the unit normal `n`: `t` made orthogonal to `n`
/// (Gram–Schmidt); None where it is parallel to `n` or zero.
#[inline]
pub fn orthogonal_tangent(n: Vec3, t: Vec3) -> Option<Vec3> {
    let t = (t - n * n.dot(t)).normalize_or_zero();
    (t != Vec3::ZERO).then_some(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit quad in the z = 0 plane facing +Z, u along +X and v along −Y (glTF's v runs down
    /// the image), as two triangles.
    fn quad() -> Mesh {
        let p = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        let mut m = Mesh::new(p, vec![[0, 1, 2], [0, 2, 3]], Some(vec![Vec3::Z; 4]), 0);
        m.uvs = Some(vec![Vec2::new(0.0, 1.0), Vec2::new(1.0, 1.0), Vec2::new(1.0, 0.0), Vec2::new(0.0, 0.0)]);
        m
    }

    #[test]
    fn a_flat_quad_gets_the_uv_axes_as_its_tangent_frame() {
        let mut m = quad();
        assert!(generate(&mut m, 0));
        let t = m.tangents.as_ref().expect("tangents");
        assert_eq!(t.len(), 4, "no seam, no split");
        for t in t {
            // T = ∂p/∂u = +X; B = w·(N × T) = w·(+Y) must be ∂p/∂v = −Y, so w = −1.
            assert!((t.truncate() - Vec3::X).length() < 1e-5, "{t}");
            assert_eq!(t.w, -1.0);
        }
        assert!(m.padded_positions().is_some());
    }

    #[test]
    fn a_uv_seam_splits_the_shared_vertices() {
        // Vertex 3's u moved from 0 to 2: the second triangle's UVs are mirrored in u about
        // the diagonal, its tangent is −X, so the shared vertices 0 and 2 are split and the
        // first triangle keeps +X.
        let mut m = quad();
        m.uvs.as_mut().expect("uvs")[3] = Vec2::new(2.0, 0.0);
        let before = m.positions.clone();
        assert!(generate(&mut m, 0));
        let t = m.tangents.as_ref().expect("tangents");
        assert!(t.len() > 4, "split: {}", t.len());
        assert_eq!(m.positions.len(), t.len());
        assert_eq!(m.uvs.as_ref().map(Vec::len), Some(t.len()));
        // Every corner still sits where it was.
        for (f, tri) in m.indices.iter().enumerate() {
            let orig = [[0, 1, 2], [0, 2, 3]][f];
            for k in 0..3 {
                assert_eq!(m.positions[tri[k] as usize], before[orig[k]]);
            }
        }
        let first = m.indices[0].map(|v| t[v as usize].truncate());
        assert!(first.iter().all(|t| (*t - Vec3::X).length() < 1e-4), "{first:?}");
        let second = m.indices[1].map(|v| t[v as usize].truncate());
        assert!(second.iter().all(|t| t.x < -0.9), "{second:?}");
        assert!(!generate(&mut quad(), 1), "no TEXCOORD_1");
    }

    #[test]
    fn orthogonal_tangent_is_unit_and_orthogonal() {
        let n = Vec3::new(0.0, 0.6, 0.8);
        let t = orthogonal_tangent(n, Vec3::new(1.0, 1.0, 0.0)).expect("t");
        assert!((t.length() - 1.0).abs() < 1e-6 && t.dot(n).abs() < 1e-6);
        assert!(orthogonal_tangent(n, n * 2.0).is_none());
    }
}
