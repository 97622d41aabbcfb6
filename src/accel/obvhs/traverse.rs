//! Traversal of the 4-wide BVH, the backend's [`Accel`] queries: the closest hit and any hit
//! over the ray's interval, nearest child first, each node's four boxes and each group's four
//! triangles tested at once by a [`Ray4`].

use glam::{Vec3, Vec4};

use super::{Node4, ObvhsAccel, Tri4, LEAF, NONE, WIDEN};
use crate::accel::{refine_hit, Accel, Hit, Ray};

/// Stack entries kept on the machine stack; deeper trees use a heap stack of the exact bound.
const STACK: usize = 64;

impl ObvhsAccel<'_> {
    /// Index (group · 4 + lane) of the closest triangle over the ray's interval that is not cut
    /// out.
    pub(super) fn closest(&self, ray: &Ray, stack: &mut [(u32, f32)]) -> Option<usize> {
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
    /// it with the shared test's arithmetic, so [`crate::accel::cut_out`] never needs its fallback.
    #[inline]
    fn cut(&self, i: usize, ray: &Ray) -> bool {
        let (geom, prim) = self.ids[i];
        crate::accel::cut_out(self.scene, geom, prim, ray, (0.0, 0.0))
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
    pub(super) fn any(&self, ray: &Ray, stack: &mut [u32]) -> bool {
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
    pub(super) fn stack_bound(&self) -> usize {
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
