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

mod build;
#[cfg(test)]
mod tests;
mod traverse;

pub use build::PRESET;

use glam::Vec4;

#[cfg(doc)]
use super::{intersect_triangle, refine_hit};
use crate::scene::Scene;

/// A child reference with this bit set is a leaf: bits 27..31 hold the group count − 1 and the low
/// 27 bits the first group; otherwise it is a node index.
const LEAF: u32 = 1 << 31;
const COUNT_SHIFT: u32 = 27;
const FIRST_MASK: u32 = (1 << COUNT_SHIFT) - 1;
/// "No child" from [`ObvhsAccel::enter`]: node 0, the root, is nobody's child.
const NONE: u32 = 0;
/// Groups one leaf may hold (the presets cap leaves at 8 triangles, i.e. 2 groups).
const MAX_GROUPS: u32 = 16;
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

impl ObvhsAccel<'_> {
    /// The group indices of a leaf reference.
    #[inline(always)]
    fn leaf_groups(r: u32) -> std::ops::Range<usize> {
        let first = (r & FIRST_MASK) as usize;
        let count = ((r >> COUNT_SHIFT) & (MAX_GROUPS - 1)) as usize + 1;
        first..first + count
    }
}
