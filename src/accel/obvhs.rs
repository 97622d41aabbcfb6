//! The pure-Rust backend: a BVH built by the `obvhs` crate, traversed here as a 4-wide BVH with
//! 4-wide triangle leaves, with the same hit semantics as Embree (closest hit and any hit over
//! `[tnear, tfar]`, back faces included).
//!
//! Why our own traversal rather than obvhs's: its BVH2 traversal tests one box at a time and one
//! triangle per call, which left it at 0.23–0.54× Embree's ray rate on the 1M-triangle bench mesh
//! (`embrace bench`, 1 and 2 threads, camera/bounce/shadow rays, three runs); its CWBVH traversal
//! is no faster here (0.28–0.36× single-thread) and clamps box entry at t = 1e-4 in absolute units,
//! which loses hits near ray origins unless every ray is shifted back. Collapsing obvhs's BVH2 into
//! 4-wide nodes and packing each leaf's triangles four to a SIMD group lifted it to 0.45–0.77× on
//! the same runs (bounce 0.46–0.57×, shadow 0.45–0.75×).
//!
//! Measured and not adopted (single thread, same rays, best of 5 interleaved passes): obvhs's
//! `small_bvh2_node` feature (no change with its BVH2 traversal, and the BVH2 is now only a build
//! intermediate); `-C target-cpu=x86-64-v3` (camera +10 %, bounce +3 %, shadow 0 %, the integrator
//! unchanged, at the cost of a binary that needs AVX2); nearest-first order for occlusion rays
//! (0.43× against 0.53× for lane order).
//!
//! Exactness: the box test is conservative (it never rejects a box that the ray meets inside the
//! interval, see `Ray4::boxes`), and the triangle test is lane for lane the very arithmetic of
//! [`intersect_triangle`], so the primitive found is the one a one-by-one search would find, and
//! [`refine_hit`] then recomputes the hit from the scene's own data.

use std::time::Duration;

use glam::{Vec3, Vec4};
use obvhs::aabb::Aabb;
use obvhs::bvh2::builder::{build_bvh2, build_bvh2_from_tris};
use obvhs::bvh2::Bvh2;
use obvhs::triangle::Triangle;
use obvhs::BvhBuildParams;

#[cfg(doc)]
use super::intersect_triangle;
use super::{refine_hit, Accel, Hit, Ray};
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

/// A child reference with this bit set is a leaf: bits 27..31 hold the group count − 1 and the low
/// 27 bits the first group; otherwise it is a node index.
const LEAF: u32 = 1 << 31;
const COUNT_SHIFT: u32 = 27;
const FIRST_MASK: u32 = (1 << COUNT_SHIFT) - 1;
/// "No child" from [`ObvhsAccel::enter`]: node 0, the root, is nobody's child.
const NONE: u32 = 0;
/// Groups one leaf may hold (the presets cap leaves at 8 triangles, i.e. 2 groups).
const MAX_GROUPS: u32 = 16;
/// Stack entries kept on the machine stack; deeper trees use a heap stack of the exact bound.
const STACK: usize = 64;
/// Relative widening of each box's exit distance: more than the few ulps of rounding in the slab
/// arithmetic, so that a ray grazing a box (entry = exit) is never rejected by rounding.
const WIDEN: f32 = 4.8e-7;

/// Four child boxes, stored per axis so that one SIMD operation tests all four.
#[derive(Clone, Copy)]
#[repr(C, align(64))]
struct Node4 {
    /// `b[0]` the minimum and `b[1]` the maximum planes, per axis, one lane per child.
    b: [[Vec4; 3]; 2],
    /// Child references (see [`LEAF`]); unused lanes have an empty box and are never entered.
    child: [u32; 4],
}

/// The child reference of unused lanes: a leaf of one group, group 0, which [`ObvhsAccel::new`]
/// fills with lanes that never hit. A finite ray never enters an unused lane, but a non-finite one
/// makes its slab test NaN, which `boxes` ignores: then it enters, finds nothing and goes on,
/// rather than re-entering the root forever (what node reference 0 here did: issue 12's
/// "index out of bounds: the len is 64 but the index is 64").
const NO_CHILD: u32 = LEAF;

/// An empty box (min +∞, max −∞) gives +∞ entry and −∞ exit for every finite ray, without NaNs.
const EMPTY: Node4 = Node4 { b: [[Vec4::INFINITY; 3], [Vec4::NEG_INFINITY; 3]], child: [NO_CHILD; 4] };

/// Four triangles as vertex 0 and the two edges from it, per axis, one lane per triangle; unused
/// lanes are all zero, whose determinant 0 is always rejected.
#[derive(Clone, Copy, Default)]
struct Tri4 {
    p0: [Vec4; 3],
    e1: [Vec4; 3],
    e2: [Vec4; 3],
}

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

/// A 4-wide BVH over every triangle of the scene, built by obvhs.
pub struct ObvhsAccel<'a> {
    scene: &'a Scene,
    /// Node 0 is the root; empty when the scene has no triangles.
    nodes: Vec<Node4>,
    /// Leaf triangles in BVH order.
    groups: Vec<Tri4>,
    /// (mesh, triangle) of lane `i % 4` of group `i / 4`.
    ids: Vec<(u32, u32)>,
    /// Levels of nodes, which bounds the traversal stack at 3 entries per level.
    depth: usize,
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

    /// The group indices of a leaf reference.
    #[inline(always)]
    fn leaf_groups(r: u32) -> std::ops::Range<usize> {
        let first = (r & FIRST_MASK) as usize;
        let count = ((r >> COUNT_SHIFT) & (MAX_GROUPS - 1)) as usize + 1;
        first..first + count
    }

    /// Index (group · 4 + lane) of the closest triangle over the ray's interval that is not cut
    /// out.
    fn closest(&self, ray: &Ray, stack: &mut [(u32, f32)]) -> Option<usize> {
        // Two instances of one traversal: opaque scenes run the one without a cut-out test.
        if self.scene.has_cutouts() {
            self.closest_in::<true>(ray, stack)
        } else {
            self.closest_in::<false>(ray, stack)
        }
    }

    /// [`ObvhsAccel::closest`], testing hits for cut-outs when `CUT`.
    #[inline(always)]
    fn closest_in<const CUT: bool>(&self, ray: &Ray, stack: &mut [(u32, f32)]) -> Option<usize> {
        if self.nodes.is_empty() {
            return None;
        }
        let r = Ray4::new(ray);
        let mut best = None;
        let mut tfar = ray.tfar;
        let mut sp = 0;
        let mut cur = 0u32;
        loop {
            if cur & LEAF != 0 {
                self.nearest_in_leaf::<CUT>(&r, ray, cur, &mut tfar, &mut best);
            } else {
                let next = self.enter(&r, cur, tfar, stack, &mut sp);
                if next != NONE {
                    cur = next;
                    continue;
                }
            }
            // Pop the next entry that is not beyond the closest hit so far (with the same widening
            // as the box test, so nothing the box test kept is dropped here).
            loop {
                if sp == 0 {
                    return best;
                }
                sp -= 1;
                let (c, t) = stack[sp];
                if t <= tfar + tfar.abs() * WIDEN {
                    cur = c;
                    break;
                }
            }
        }
    }

    /// Tests the triangles of leaf `leaf`, keeping the nearest hit in (`tfar`, `best`); with `CUT`,
    /// a hit in a cut-out is passed over (the traversal goes on behind it).
    #[inline(always)]
    fn nearest_in_leaf<const CUT: bool>(
        &self,
        r: &Ray4,
        ray: &Ray,
        leaf: u32,
        tfar: &mut f32,
        best: &mut Option<usize>,
    ) {
        for g in Self::leaf_groups(leaf) {
            let (mut m, t) = r.triangles(&self.groups[g], *tfar);
            let t = t.to_array();
            // Lane order, strictly nearer only: the same choice as testing one by one.
            while m != 0 {
                let lane = (m.trailing_zeros() & 3) as usize;
                if t[lane] < *tfar && !(CUT && self.cut(g * 4 + lane, ray)) {
                    *tfar = t[lane];
                    *best = Some(g * 4 + lane);
                }
                m &= m - 1;
            }
        }
    }

    /// Whether the hit of `ray` on the triangle in slot `i` is cut out. The lane test accepted
    /// it with the shared test's arithmetic, so [`super::cut_out`] never needs its fallback.
    #[inline]
    fn cut(&self, i: usize, ray: &Ray) -> bool {
        let (geom, prim) = self.ids[i];
        super::cut_out(self.scene, geom, prim, ray, (0.0, 0.0))
    }

    /// Whether group `g` holds a triangle the ray hits (and, with `CUT`, that is not cut out there).
    #[inline(always)]
    fn occludes<const CUT: bool>(&self, r: &Ray4, ray: &Ray, g: usize) -> bool {
        let mut m = r.triangles(&self.groups[g], ray.tfar).0;
        if !CUT {
            return m != 0;
        }
        while m != 0 {
            if !self.cut(g * 4 + (m.trailing_zeros() & 3) as usize, ray) {
                return true;
            }
            m &= m - 1;
        }
        false
    }

    /// The nearest child of node `node` that the ray meets, the others pushed farthest first
    /// (their entry distances with them); [`NONE`] when it meets none.
    #[inline(always)]
    fn enter(&self, r: &Ray4, node: u32, tfar: f32, stack: &mut [(u32, f32)], sp: &mut usize) -> u32 {
        let n = &self.nodes[node as usize];
        let (mut m, near) = r.boxes(n, tfar);
        if m == 0 {
            return NONE;
        }
        let tn = near.to_array();
        let a = (m.trailing_zeros() & 3) as usize;
        m &= m - 1;
        if m == 0 {
            return n.child[a];
        }
        let b = (m.trailing_zeros() & 3) as usize;
        m &= m - 1;
        if m == 0 {
            let (near, far) = if tn[a] <= tn[b] { (a, b) } else { (b, a) };
            stack[*sp] = (n.child[far], tn[far]);
            *sp += 1;
            return n.child[near];
        }
        // Three or four children: insertion sort by entry distance, farthest first.
        let mut order = [a, b, 0, 0];
        let mut k = 2;
        while m != 0 {
            order[k & 3] = (m.trailing_zeros() & 3) as usize;
            k += 1;
            m &= m - 1;
        }
        for i in 1..k {
            let mut j = i;
            while j > 0 && tn[order[j - 1]] < tn[order[j]] {
                order.swap(j - 1, j);
                j -= 1;
            }
        }
        for &c in &order[..k - 1] {
            stack[*sp] = (n.child[c], tn[c]);
            *sp += 1;
        }
        n.child[order[k - 1]]
    }

    /// Whether any triangle meets the ray over its interval where it is not cut out.
    fn any(&self, ray: &Ray, stack: &mut [u32]) -> bool {
        if self.scene.has_cutouts() {
            self.any_in::<true>(ray, stack)
        } else {
            self.any_in::<false>(ray, stack)
        }
    }

    /// [`ObvhsAccel::any`], testing hits for cut-outs when `CUT`.
    #[inline(always)]
    fn any_in<const CUT: bool>(&self, ray: &Ray, stack: &mut [u32]) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        let r = Ray4::new(ray);
        let mut sp = 0;
        let mut cur = 0u32;
        loop {
            if cur & LEAF != 0 {
                if Self::leaf_groups(cur).any(|g| self.occludes::<CUT>(&r, ray, g)) {
                    return true;
                }
            } else {
                let n = &self.nodes[cur as usize];
                let (mut m, _) = r.boxes(n, ray.tfar);
                if m != 0 {
                    // Any hit ends the search, so children are taken in lane order.
                    cur = n.child[(m.trailing_zeros() & 3) as usize];
                    m &= m - 1;
                    while m != 0 {
                        stack[sp] = n.child[(m.trailing_zeros() & 3) as usize];
                        sp += 1;
                        m &= m - 1;
                    }
                    continue;
                }
            }
            if sp == 0 {
                return false;
            }
            sp -= 1;
            cur = stack[sp];
        }
    }

    /// Stack entries a traversal may need: at most 3 pushed per level.
    fn stack_bound(&self) -> usize {
        3 * self.depth + 1
    }
}

/// A ray prepared for 4-wide tests: every component splatted over the lanes.
struct Ray4 {
    org: [Vec4; 3],
    dir: [Vec4; 3],
    inv: [Vec4; 3],
    /// 1 where the direction's sign bit is set: the maximum plane is then the entry plane.
    neg: [usize; 3],
    tnear: Vec4,
}

impl Ray4 {
    #[inline(always)]
    fn new(ray: &Ray) -> Self {
        // A zero component gives ±∞ (never a capped finite value, which could reject boxes far
        // along the ray); the NaN of 0·∞ for an origin on a slab plane is dropped in `boxes`.
        let inv = Vec3::ONE / ray.dir;
        let (o, d) = (ray.org, ray.dir);
        Ray4 {
            org: [Vec4::splat(o.x), Vec4::splat(o.y), Vec4::splat(o.z)],
            dir: [Vec4::splat(d.x), Vec4::splat(d.y), Vec4::splat(d.z)],
            inv: [Vec4::splat(inv.x), Vec4::splat(inv.y), Vec4::splat(inv.z)],
            neg: [d.x.is_sign_negative() as usize, d.y.is_sign_negative() as usize, d.z.is_sign_negative() as usize],
            tnear: Vec4::splat(ray.tnear),
        }
    }

    /// Which of the four boxes the ray meets within `[tnear, tfar]` (bit per lane), and the entry
    /// distances.
    #[inline(always)]
    fn boxes(&self, n: &Node4, tfar: f32) -> (u32, Vec4) {
        let [sx, sy, sz] = self.neg;
        // (plane − origin) · inv rather than plane · inv − origin · inv: no cancellation far from
        // the origin of coordinates.
        let slab = |side: usize, axis: usize| (n.b[side & 1][axis] - self.org[axis]) * self.inv[axis];
        // `a.max(acc)` and `a.min(acc)` return `acc` when `a` is NaN (SSE semantics, and f32's
        // scalar ones), so a NaN slab is ignored rather than rejecting the box.
        let near = slab(sx, 0).max(slab(sy, 1).max(slab(sz, 2).max(self.tnear)));
        let far = slab(sx ^ 1, 0).min(slab(sy ^ 1, 1).min(slab(sz ^ 1, 2).min(Vec4::splat(tfar))));
        let far = far + far.abs() * Vec4::splat(WIDEN);
        (near.cmple(far).bitmask(), near)
    }

    /// Which of the four triangles the ray hits within `[tnear, tfar]`, and their distances: per
    /// lane exactly the operations, in the same order, and the same accept conditions as
    /// `intersect_triangle`, so that a lane accepts precisely when it would and with the same t.
    #[inline(always)]
    fn triangles(&self, g: &Tri4, tfar: f32) -> (u32, Vec4) {
        let [ox, oy, oz] = self.org;
        let [dx, dy, dz] = self.dir;
        let [e1x, e1y, e1z] = g.e1;
        let [e2x, e2y, e2z] = g.e2;
        // pv = dir × e2, det = e1 · pv
        let pvx = dy * e2z - e2y * dz;
        let pvy = dz * e2x - e2z * dx;
        let pvz = dx * e2y - e2x * dy;
        let det = e1x * pvx + e1y * pvy + e1z * pvz;
        let inv = Vec4::ONE / det;
        // tv = org − p0, u = (tv · pv) / det, qv = tv × e1, v = (dir · qv) / det, t = (e2 · qv) / det
        let tvx = ox - g.p0[0];
        let tvy = oy - g.p0[1];
        let tvz = oz - g.p0[2];
        let u = (tvx * pvx + tvy * pvy + tvz * pvz) * inv;
        let qvx = tvy * e1z - e1y * tvz;
        let qvy = tvz * e1x - e1z * tvx;
        let qvz = tvx * e1y - e1x * tvy;
        let v = (dx * qvx + dy * qvy + dz * qvz) * inv;
        let t = (e2x * qvx + e2y * qvy + e2z * qvz) * inv;
        // The scalar test's rejections, negated; `!(v < 0)` and `!(u + v > 1)` keep its NaN cases.
        let ok = det.cmpne(Vec4::ZERO)
            & det.abs().cmplt(Vec4::INFINITY)
            & u.cmpge(Vec4::ZERO)
            & u.cmple(Vec4::ONE)
            & !v.cmplt(Vec4::ZERO)
            & !(u + v).cmpgt(Vec4::ONE)
            & t.cmpge(self.tnear)
            & t.cmple(Vec4::splat(tfar));
        (ok.bitmask(), t)
    }
}

impl Accel for ObvhsAccel<'_> {
    fn intersect(&self, ray: &Ray) -> Option<Hit> {
        debug_assert!(ray.is_valid(), "a ray no backend may trace reached obvhs: {ray:?}");
        let bound = self.stack_bound();
        let found = if bound <= STACK {
            self.closest(ray, &mut [(0, 0.0); STACK])
        } else {
            self.closest(ray, &mut vec![(0, 0.0); bound])
        }?;
        let (g, p) = self.ids[found];
        refine_hit(&self.scene.meshes[g as usize], g, p, ray)
    }

    fn occluded(&self, ray: &Ray) -> bool {
        debug_assert!(ray.is_valid(), "a ray no backend may trace reached obvhs: {ray:?}");
        let bound = self.stack_bound();
        if bound <= STACK {
            self.any(ray, &mut [0; STACK])
        } else {
            self.any(ray, &mut vec![0; bound])
        }
    }

    fn name(&self) -> &'static str {
        "obvhs"
    }

    fn memory_bytes(&self) -> usize {
        std::mem::size_of_val(self.nodes.as_slice())
            + std::mem::size_of_val(self.groups.as_slice())
            + std::mem::size_of_val(self.ids.as_slice())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::intersect_triangle;
    use crate::scene::Mesh;

    /// A soup of random triangles in a box of side `scale`, so that distances of 1e-4 and below
    /// matter at the small scale.
    fn soup(n: usize, scale: f32, rnd: &mut impl FnMut() -> f32) -> Scene {
        let mut positions = Vec::new();
        let mut indices = Vec::new();
        for i in 0..n as u32 {
            let c = Vec3::new(rnd(), rnd(), rnd()) * scale;
            for _ in 0..3 {
                positions.push(c + (Vec3::new(rnd(), rnd(), rnd()) - 0.5) * 0.1 * scale);
            }
            indices.push([3 * i, 3 * i + 1, 3 * i + 2]);
        }
        Scene {
            path: "soup".into(),
            meshes: vec![Mesh::new(positions, indices, None, 0)],
            materials: Vec::new(),
            textures: Vec::new(),
            cutouts: Vec::new(),
            features: Default::default(),
            cameras: Vec::new(),
            bounds: (Vec3::ZERO, Vec3::splat(scale)),
            environment: None,
            warnings: Vec::new(),
        }
    }

    /// The nearest t over all triangles, by brute force with the shared test.
    fn nearest(scene: &Scene, ray: &Ray) -> Option<f32> {
        let m = &scene.meshes[0];
        (0..m.indices.len())
            .filter_map(|i| {
                let [a, b, c] = m.triangle(i);
                intersect_triangle(ray, a, b, c).map(|h| h.0)
            })
            .min_by(f32::total_cmp)
    }

    #[test]
    fn hits_are_the_true_nearest_and_occlusion_agrees() {
        let mut rng = crate::sampling::xorshift::XorShift64::new(0x2545_F491_4F6C_DD1D);
        let mut rnd = move || rng.next_f32();
        for scale in [1e-3f32, 1.0, 1e3] {
            let scene = soup(3000, scale, &mut rnd);
            let accel = ObvhsAccel::new(&scene).expect("build");
            let mesh = &scene.meshes[0];
            let mut hits = 0;
            for k in 0..3000 {
                // Origins on a triangle (self-hits at t ≈ 0), or anywhere in the box; directions
                // random with random lengths, or along an axis (zero components); some segments.
                let [a, b, c] = mesh.triangle(k % mesh.indices.len());
                let (u, v) = (rnd() * 0.5, rnd() * 0.5);
                let org =
                    if k % 2 == 0 { a + (b - a) * u + (c - a) * v } else { Vec3::new(rnd(), rnd(), rnd()) * scale };
                let mut dir = (Vec3::new(rnd(), rnd(), rnd()) - 0.5) * (0.01 + 10.0 * rnd());
                if k % 5 == 0 {
                    dir = Vec3::ZERO;
                    dir[k % 3] = if rnd() < 0.5 { -1.0 } else { 1.0 };
                }
                let mut ray = Ray::new(org, dir);
                if k % 3 == 0 {
                    ray.tfar = rnd() * scale;
                }
                if k % 7 == 0 {
                    ray.tnear = rnd() * 1e-3 * scale;
                }
                let want = nearest(&scene, &ray);
                let got = accel.intersect(&ray).map(|hit| hit.t);
                assert_eq!(got.map(f32::to_bits), want.map(f32::to_bits), "scale {scale}, ray {k}: {ray:?}");
                assert_eq!(accel.occluded(&ray), want.is_some(), "scale {scale}, ray {k}: {ray:?}");
                hits += want.is_some() as usize;
            }
            assert!(hits > 500, "too few hits to mean anything: {hits}");
        }
    }

    #[test]
    fn non_finite_rays_end_without_entering_unused_lanes() {
        // Issue 12: an infinite origin made every slab test NaN, unused lanes (then child 0, the
        // root) were entered, and the root was pushed until the 64-entry stack overflowed. The
        // integrator never traces such rays (and the entry points assert it in debug builds), so
        // the traversal is called directly here.
        use rand_core::{RngCore, SeedableRng};
        let mut rng = rand_pcg::Pcg32::seed_from_u64(12);
        let scene = soup(2000, 1.0, &mut || (rng.next_u32() >> 8) as f32 / (1u32 << 24) as f32);
        let accel = ObvhsAccel::new(&scene).expect("build");
        let bound = accel.stack_bound();
        for (org, dir) in [
            (Vec3::new(0.5, 0.5, f32::INFINITY), Vec3::NEG_Z),
            (Vec3::splat(f32::NAN), Vec3::X),
            (Vec3::splat(0.5), Vec3::new(f32::NAN, 0.0, 1.0)),
            (Vec3::splat(0.5), Vec3::new(f32::INFINITY, 1.0, 0.0)),
        ] {
            let ray = Ray::new(org, dir);
            assert!(!ray.is_valid());
            assert_eq!(accel.closest(&ray, &mut vec![(0, 0.0); bound]), None, "{ray:?}");
            assert!(!accel.any(&ray, &mut vec![0; bound]), "{ray:?}");
        }
    }

    /// A scene of one mesh of the given triangles.
    fn scene_of(tris: &[[Vec3; 3]]) -> Scene {
        let positions = tris.iter().flatten().copied().collect();
        let indices = (0..tris.len() as u32).map(|i| [3 * i, 3 * i + 1, 3 * i + 2]).collect();
        Scene { meshes: vec![Mesh::new(positions, indices, None, 0)], ..soup(0, 1.0, &mut || 0.5) }
    }

    /// Traverses with a stack of exactly `stack_bound()` entries (an overflow panics), and checks
    /// closest hits and occlusion against brute force.
    fn agrees_with_brute_force(scene: &Scene, rays: &[Ray]) -> usize {
        let accel = ObvhsAccel::new(scene).expect("build");
        let bound = accel.stack_bound();
        let mut hits = 0;
        for ray in rays {
            let want = nearest(scene, ray);
            let got = accel.closest(ray, &mut vec![(0, 0.0); bound]).map(|i| {
                let (g, p) = accel.ids[i];
                let [a, b, c] = scene.meshes[g as usize].triangle(p as usize);
                intersect_triangle(ray, a, b, c).expect("the found triangle is hit").0
            });
            assert_eq!(got.map(f32::to_bits), want.map(f32::to_bits), "{ray:?}");
            assert_eq!(accel.any(ray, &mut vec![0; bound]), want.is_some(), "{ray:?}");
            hits += want.is_some() as usize;
        }
        hits
    }

    /// Rays from a ring around the origin towards points near it.
    fn rays_at_origin(n: usize, radius: f32) -> Vec<Ray> {
        (0..n)
            .map(|k| {
                let a = k as f32 * 2.399_963; // the golden angle: spread without a generator
                let org = Vec3::new(a.cos(), 0.3 * (k % 7) as f32 - 0.9, a.sin()) * radius;
                let target = Vec3::new((k % 5) as f32 - 2.0, (k % 3) as f32 - 1.0, 0.0) * 0.01 * radius;
                Ray::new(org, target - org)
            })
            .collect()
    }

    #[test]
    fn thousands_of_identical_triangles() {
        let tri = [Vec3::new(-1.0, -1.0, 0.0), Vec3::new(1.0, -1.0, 0.0), Vec3::new(0.0, 1.0, 0.0)];
        let scene = scene_of(&vec![tri; 5000]);
        let accel = ObvhsAccel::new(&scene).expect("build");
        // One cluster of 5000: a 4-ary subtree of 64-triangle leaves, log4(5000 / 64) + 1 levels.
        assert!(accel.depth <= 5, "depth {} for identical triangles", accel.depth);
        let hits = agrees_with_brute_force(&scene, &rays_at_origin(200, 3.0));
        assert!(hits > 100, "{hits}");
    }

    #[test]
    fn a_million_coincident_points() {
        // Degenerate triangles (the loader drops them, the backend must still cope): every corner
        // at one point, so every box is that point and no split separates anything.
        let p = Vec3::new(0.25, 0.5, -0.75);
        let scene = scene_of(&vec![[p; 3]; 1_000_000 / 3]);
        let accel = ObvhsAccel::new(&scene).expect("build");
        assert!(accel.depth <= 8, "depth {}", accel.depth);
        let mut rays = rays_at_origin(50, 2.0);
        rays.extend((0..50).map(|k| Ray::new(p - Vec3::X * (1.0 + k as f32), Vec3::X)));
        assert_eq!(agrees_with_brute_force(&scene, &rays), 0);
    }

    #[test]
    fn a_huge_triangle_among_small_ones() {
        // A 1e30-wide triangle: its own test overflows (det = inf: never hit), and its box covers
        // everything, which must not hide the small triangles' hits.
        let mut rng = rand_pcg::Pcg32::new(3, 5);
        let mut rnd = || (rand_core::RngCore::next_u32(&mut rng) >> 8) as f32 / (1u32 << 24) as f32;
        let mut tris: Vec<[Vec3; 3]> = (0..500)
            .map(|_| {
                let c = Vec3::new(rnd(), rnd(), rnd()) - 0.5;
                [c, c + Vec3::new(0.05, 0.0, 0.01), c + Vec3::new(0.0, 0.05, 0.02)]
            })
            .collect();
        tris.insert(250, [Vec3::new(-1e30, -1e30, 0.1), Vec3::new(1e30, -1e30, 0.1), Vec3::new(0.0, 1e30, 0.1)]);
        let scene = scene_of(&tris);
        let hits = agrees_with_brute_force(&scene, &rays_at_origin(400, 2.0));
        assert!(hits > 20, "{hits}");
    }

    #[test]
    fn an_empty_scene_is_never_hit() {
        let scene = soup(0, 1.0, &mut || 0.5);
        let accel = ObvhsAccel::new(&scene).expect("build");
        let ray = Ray::new(Vec3::ZERO, Vec3::X);
        assert!(accel.intersect(&ray).is_none());
        assert!(!accel.occluded(&ray));
    }
}
