//! Building the 4-wide BVH: obvhs builds a binary BVH over the triangles (or, where many share
//! one bounding box, over [`Clusters`] of them), which is collapsed into 4-wide nodes whose leaves
//! pack their triangles four to a [`Tri4`] group.

use std::time::Duration;

use glam::Vec3;
use obvhs::aabb::Aabb;
use obvhs::bvh2::builder::{build_bvh2, build_bvh2_from_tris};
use obvhs::bvh2::Bvh2;
use obvhs::triangle::Triangle;
use obvhs::BvhBuildParams;

use super::{ObvhsAccel, Tri4, COUNT_SHIFT, EMPTY, FIRST_MASK, LEAF, MAX_GROUPS};
use crate::error::{Error, Result};
use crate::scene::Scene;

/// The build preset, chosen by measurement on the 1M-triangle bench mesh (ray rate as a fraction
/// of Embree's on the same rays, same process): the fast, medium, slow and very-slow presets traced
/// within 5 % of each other with the BVH2 traversal and within 4 % with the 4-wide one (fast
/// 0.58/0.57/0.58× camera/bounce/shadow, medium 0.58/0.55/0.55×; leaf sizes 4 or 8 and collapse
/// costs 2–5 also within 4 %). Against fast, very-fast traced at the same rates within the noise
/// of two alternating rounds (0.55–0.66× against 0.49–0.70×, 1 and 2 threads) and built in
/// 0.44–0.54 s against 0.63 s (Embree: 0.23–0.28 s), so it wins.
pub const PRESET: fn() -> BvhBuildParams = BvhBuildParams::very_fast_build;

/// What the collapse into 4-wide nodes reads: the triangles, their (mesh, triangle) ids, and
/// the clusters the BVH2 was built over, if it was.
struct Input<'t> {
    tris: &'t [Triangle],
    ids: &'t [(u32, u32)],
    clusters: Option<&'t Clusters>,
}

/// Triangles gathered by bitwise-identical bounding box, so that obvhs builds over one box per
/// cluster. Its PLOC builder merges only mutual nearest neighbours; when all neighbours' merge
/// costs tie, as for identical boxes, that is one merge per pass: n passes and a chain n deep
/// (measured with the preset: 20 000 identical triangles 2.2 s and depth 19 993, 100 000 57 s
/// and depth 99 993; a million coincident points would take hours). A cluster's triangles are
/// inseparable by boxes anyway; [`ObvhsAccel::leaf_or_subtree`] gives big ones a balanced
/// 4-ary subtree.
struct Clusters {
    /// Triangle indices, cluster after cluster, each in increasing order.
    members: Vec<u32>,
    /// Cluster `c` is `members[start[c]..start[c + 1]]`.
    start: Vec<u32>,
    /// Each cluster's box.
    boxes: Vec<Aabb>,
}

impl Clusters {
    /// The clusters, when some box may be shared by at least [`MIN_CLUSTER`] triangles; None in
    /// the common case (obvhs then builds over the triangles, exactly as without this step).
    /// Clusters come in the order of their first triangle.
    fn of(tris: &[Triangle]) -> Option<Clusters> {
        if !Self::may_have_big_ones(tris) {
            return None;
        }
        use rayon::slice::ParallelSliceMut;
        let mut keyed: Vec<([u32; 6], u32)> = tris.iter().enumerate().map(|(i, t)| (box_bits(t), i as u32)).collect();
        keyed.par_sort_unstable();
        // Runs of one key, each already in increasing triangle order, ordered by first triangle.
        let mut runs: Vec<&[([u32; 6], u32)]> = keyed.chunk_by(|a, b| a.0 == b.0).collect();
        runs.sort_unstable_by_key(|r| r[0].1);
        let mut c = Clusters { members: Vec::with_capacity(tris.len()), start: vec![0], boxes: Vec::new() };
        for run in runs {
            c.members.extend(run.iter().map(|k| k.1));
            c.start.push(c.members.len() as u32);
            c.boxes.push(tris[run[0].1 as usize].aabb());
        }
        Some(c)
    }

    /// Counts boxes per bucket of a hash (a few ns a triangle, where the exact clustering's sort
    /// costs more than a tenth of the build): a bucket far above the mean (by 8 standard deviations of
    /// a uniform hash, plus [`MIN_CLUSTER`]) may hold a big cluster. Clusters smaller than that
    /// may go undetected; their chains are at most that deep.
    fn may_have_big_ones(tris: &[Triangle]) -> bool {
        const BUCKETS: usize = 4096;
        let mut count = vec![0u32; BUCKETS];
        for t in tris {
            // The minimum corner is enough for a pre-check (identical boxes share it).
            let [x, y, z] = t.v0.min(t.v1).min(t.v2).to_array().map(|c| c.to_bits() as u64);
            let h = (x ^ y.rotate_left(21) ^ z.rotate_left(42)).wrapping_mul(0x517c_c1b7_2722_0a95);
            count[(h >> 52) as usize] += 1;
        }
        let mean = tris.len() as f64 / BUCKETS as f64;
        let limit = mean + 8.0 * mean.sqrt() + MIN_CLUSTER as f64;
        count.iter().any(|&c| c as f64 > limit)
    }

    /// The triangles of cluster `c`.
    fn members(&self, c: u32) -> &[u32] {
        &self.members[self.start[c as usize] as usize..self.start[c as usize + 1] as usize]
    }
}

/// Clusters of fewer identical boxes than this are left to obvhs (a chain this deep is harmless).
const MIN_CLUSTER: usize = 64;

/// The bits of a triangle's bounding box, which identical boxes share.
fn box_bits(t: &Triangle) -> [u32; 6] {
    let b = t.aabb();
    [b.min.x, b.min.y, b.min.z, b.max.x, b.max.y, b.max.z].map(f32::to_bits)
}

impl<'a> ObvhsAccel<'a> {
    /// Builds the BVH (the scene's triangles are gathered once for the build, then dropped).
    pub fn new(scene: &'a Scene) -> Result<Self> {
        let mut tris = Vec::with_capacity(scene.triangle_count());
        let mut ids = Vec::with_capacity(scene.triangle_count());
        for (g, mesh) in scene.meshes.iter().enumerate() {
            for i in 0..mesh.indices.len() {
                let [a, b, c] = mesh.triangle(i);
                tris.push(Triangle { v0: a.into(), v1: b.into(), v2: c.into() });
                ids.push((g as u32, i as u32));
            }
        }
        // Every group holds at least one triangle, so this also bounds the group index.
        if tris.len() > FIRST_MASK as usize {
            return Err(Error::input(format!("scene has more than {FIRST_MASK} triangles, the obvhs backend's limit")));
        }
        let mut core = Duration::ZERO;
        let clusters = Clusters::of(&tris);
        let bvh = match &clusters {
            None => build_bvh2_from_tris(&tris, PRESET(), &mut core),
            Some(c) => build_bvh2(&c.boxes, PRESET(), &mut core),
        };
        // Group 0 is NO_CHILD's: all lanes zero, rejected by every ray (determinant 0 or NaN).
        let mut accel =
            ObvhsAccel { scene, nodes: Vec::new(), groups: vec![Tri4::default()], ids: vec![(0, 0); 4], depth: 0 };
        accel.collapse(&bvh, &Input { tris: &tris, ids: &ids, clusters: clusters.as_ref() })?;
        Ok(accel)
    }

    /// Turns the binary BVH into 4-wide nodes, each opening the children with the largest surface
    /// area until it has four, and packs every leaf's triangles into groups of four.
    fn collapse(&mut self, bvh: &Bvh2, input: &Input) -> Result<()> {
        let src = &bvh.nodes;
        if src.is_empty() {
            return Ok(());
        }
        self.nodes.push(EMPTY);
        // (our node, its BVH2 node, its level)
        let mut work = vec![(0usize, 0usize, 1usize)];
        while let Some((dst, at, level)) = work.pop() {
            self.depth = self.depth.max(level);
            let mut kids = [at, 0, 0, 0];
            let mut k = 1;
            if !src[at].is_leaf() {
                kids[0] = src[at].first_index as usize;
                kids[1] = kids[0] + 1;
                k = 2;
            }
            while k < 4 {
                let area = |i: usize| src[kids[i]].aabb().half_area();
                let inner = (0..k).filter(|&i| !src[kids[i]].is_leaf());
                let Some(i) = inner.max_by(|&i, &j| area(i).total_cmp(&area(j))) else { break };
                let first = src[kids[i]].first_index as usize;
                kids[i] = first;
                kids[k] = first + 1;
                k += 1;
            }
            let mut node = EMPTY;
            for (lane, &kid) in kids[..k].iter().enumerate() {
                let n = &src[kid];
                for axis in 0..3 {
                    node.b[0][axis][lane] = n.aabb().min[axis];
                    node.b[1][axis][lane] = n.aabb().max[axis];
                }
                node.child[lane] = if n.is_leaf() {
                    let slots = &bvh.primitive_indices[n.first_index as usize..(n.first_index + n.prim_count) as usize];
                    match input.clusters {
                        None => self.leaf(slots, input)?,
                        Some(c) => {
                            let prims: Vec<u32> = slots.iter().flat_map(|&s| c.members(s)).copied().collect();
                            self.leaf_or_subtree(&prims, n.aabb(), level + 1, input)?
                        }
                    }
                } else {
                    self.nodes.push(EMPTY);
                    work.push((self.nodes.len() - 1, kid, level + 1));
                    (self.nodes.len() - 1) as u32
                };
            }
            self.nodes[dst] = node;
        }
        Ok(())
    }

    /// A leaf of `prims` if they fit one, else a node at `level` whose four lanes, all of box
    /// `bounds` (they share it: no box separates them), split them in quarters, recursively.
    fn leaf_or_subtree(&mut self, prims: &[u32], bounds: &Aabb, level: usize, input: &Input) -> Result<u32> {
        if prims.len() <= 4 * MAX_GROUPS as usize {
            return self.leaf(prims, input);
        }
        self.depth = self.depth.max(level);
        let at = self.nodes.len();
        self.nodes.push(EMPTY);
        let mut node = EMPTY;
        for (lane, quarter) in prims.chunks(prims.len().div_ceil(4)).enumerate() {
            for axis in 0..3 {
                node.b[0][axis][lane] = bounds.min[axis];
                node.b[1][axis][lane] = bounds.max[axis];
            }
            node.child[lane] = self.leaf_or_subtree(quarter, bounds, level + 1, input)?;
        }
        self.nodes[at] = node;
        Ok(at as u32)
    }

    /// Appends the groups of one leaf; returns its child reference.
    fn leaf(&mut self, prims: &[u32], input: &Input) -> Result<u32> {
        let first = self.groups.len() as u32;
        for chunk in prims.chunks(4) {
            let mut g = Tri4::default();
            for (lane, &p) in chunk.iter().enumerate() {
                let t = &input.tris[p as usize];
                let (v0, v1, v2) = (Vec3::from(t.v0), Vec3::from(t.v1), Vec3::from(t.v2));
                // The same subtractions intersect_triangle does, done once.
                let (e1, e2) = (v1 - v0, v2 - v0);
                for axis in 0..3 {
                    g.p0[axis][lane] = v0[axis];
                    g.e1[axis][lane] = e1[axis];
                    g.e2[axis][lane] = e2[axis];
                }
                self.ids.push(input.ids[p as usize]);
            }
            self.ids.resize(self.ids.len().next_multiple_of(4), (0, 0));
            self.groups.push(g);
        }
        let count = self.groups.len() as u32 - first;
        if count == 0 || count > MAX_GROUPS {
            return Err(Error::internal(format!("obvhs leaf of {} triangles", prims.len())));
        }
        Ok(LEAF | (count - 1) << COUNT_SHIFT | first)
    }
}
