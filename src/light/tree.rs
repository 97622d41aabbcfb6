//! The light tree: a binary BVH over the emissive triangles whose nodes keep bounds, power and
//! a cone of emission directions, so that a shading point chooses among 10⁵ emitters in
//! O(log n) by how much each subtree can light it (Conty Estevez and Kulla 2018, as pbrt-v4's
//! `BVHLightSampler`).
//!
//! Sampling walks down from the root, choosing a child with probability proportional to its
//! [`LightBounds::importance`] at (p, n) and rescaling the uniform into the chosen interval;
//! [`LightTree::pmf`] walks the same path from the root to a leaf (each light keeps its bit
//! trail), with the same arithmetic, so the probability it returns for MIS is exactly the one
//! sampling used.

use glam::Vec3;
use std::f32::consts::PI;

use super::triangle::{angle_between, rotate};
use crate::sampling::ONE_MINUS_EPSILON;

/// Bounds of a set of emitters: box, power, and the cone holding their normals (axis, cos θ_o)
/// widened by the emission spread θ_e (π/2 for one-sided Lambertian faces).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightBounds {
    /// Box minimum.
    pub lo: Vec3,
    /// Box maximum.
    pub hi: Vec3,
    /// Power Φ (luminance, W).
    pub phi: f32,
    /// Axis of the normals' cone (unit).
    pub axis: Vec3,
    /// cos θ_o of the normals' cone.
    pub cos_o: f32,
    /// cos θ_e: how far past the normals' cone light leaves.
    pub cos_e: f32,
}

/// cos(a − b) clamped at 1 when a < b, from sines and cosines.
#[inline]
fn cos_sub_clamped(sin_a: f32, cos_a: f32, sin_b: f32, cos_b: f32) -> f32 {
    if cos_a > cos_b {
        1.0
    } else {
        cos_a * cos_b + sin_a * sin_b
    }
}

/// sin(a − b) clamped at 0 when a < b.
#[inline]
fn sin_sub_clamped(sin_a: f32, cos_a: f32, sin_b: f32, cos_b: f32) -> f32 {
    if cos_a > cos_b {
        0.0
    } else {
        sin_a * cos_b - cos_a * sin_b
    }
}

#[inline]
fn safe_sqrt(x: f32) -> f32 {
    x.max(0.0).sqrt()
}

impl LightBounds {
    /// The bounds of one one-sided triangle `v` of power `phi`.
    pub fn triangle(v: &[Vec3; 3], phi: f32) -> Self {
        let n = (v[1] - v[0]).cross(v[2] - v[0]).normalize_or_zero();
        LightBounds { lo: v[0].min(v[1]).min(v[2]), hi: v[0].max(v[1]).max(v[2]), phi, axis: n, cos_o: 1.0, cos_e: 0.0 }
    }

    /// The bounds of both (pbrt-v4's `Union` of light bounds and of direction cones).
    pub fn union(&self, b: &LightBounds) -> Self {
        if self.phi == 0.0 {
            return *b;
        }
        if b.phi == 0.0 {
            return *self;
        }
        let (axis, cos_o) = cone_union((self.axis, self.cos_o), (b.axis, b.cos_o));
        LightBounds {
            lo: self.lo.min(b.lo),
            hi: self.hi.max(b.hi),
            phi: self.phi + b.phi,
            axis,
            cos_o,
            cos_e: self.cos_e.min(b.cos_e),
        }
    }

    /// How much these emitters may light a point `p` with normal `n` (zero only where none of
    /// them can): Φ·cos θ′/d², θ′ the angle from the normals' cone to p less the box's angular
    /// radius, times the cosine bound at p, d clamped below by the box's half diagonal.
    pub fn importance(&self, p: Vec3, n: Vec3) -> f32 {
        let pc = (self.lo + self.hi) * 0.5;
        let d2 = p.distance_squared(pc).max((self.hi - self.lo).length() * 0.5);
        let wi = (p - pc).normalize_or_zero();
        let cos_w = self.axis.dot(wi);
        let sin_w = safe_sqrt(1.0 - cos_w * cos_w);
        // The angular radius of the box's bounding sphere seen from p (the whole sphere inside).
        let r2 = (self.hi - self.lo).length_squared() * 0.25;
        let dc2 = p.distance_squared(pc);
        let cos_b = if dc2 < r2 { -1.0 } else { safe_sqrt(1.0 - r2 / dc2) };
        let sin_b = safe_sqrt(1.0 - cos_b * cos_b);
        let sin_o = safe_sqrt(1.0 - self.cos_o * self.cos_o);
        let cos_x = cos_sub_clamped(sin_w, cos_w, sin_o, self.cos_o);
        let sin_x = sin_sub_clamped(sin_w, cos_w, sin_o, self.cos_o);
        let cos_p = cos_sub_clamped(sin_x, cos_x, sin_b, cos_b);
        if cos_p <= self.cos_e {
            return 0.0;
        }
        let mut importance = self.phi * cos_p / d2;
        if n != Vec3::ZERO {
            let cos_i = wi.dot(n).abs();
            let sin_i = safe_sqrt(1.0 - cos_i * cos_i);
            importance *= cos_sub_clamped(sin_i, cos_i, sin_b, cos_b);
        }
        if importance.is_finite() {
            importance.max(0.0)
        } else {
            0.0
        }
    }
}

/// The smallest cone (axis, cos θ) holding both (pbrt-v4's `Union` of `DirectionCone`s).
fn cone_union(a: (Vec3, f32), b: (Vec3, f32)) -> (Vec3, f32) {
    let (theta_a, theta_b) = (a.1.clamp(-1.0, 1.0).acos(), b.1.clamp(-1.0, 1.0).acos());
    let theta_d = angle_between(a.0, b.0);
    if (theta_d + theta_b).min(PI) <= theta_a {
        return a;
    }
    if (theta_d + theta_a).min(PI) <= theta_b {
        return b;
    }
    let theta_o = (theta_a + theta_d + theta_b) / 2.0;
    if theta_o >= PI {
        return (Vec3::Z, -1.0);
    }
    let wr = a.0.cross(b.0);
    if wr.length_squared() == 0.0 {
        return (Vec3::Z, -1.0);
    }
    let w = rotate(a.0, wr.normalize(), theta_o - theta_a).normalize();
    // Widened by a hair, so that rounding cannot leave a member's normal just outside.
    (w, (theta_o + 1e-5).min(PI).cos())
}

/// A node: its bounds and either a leaf's light or an inner node's second child (the first
/// is the next node).
#[derive(Clone, Copy, Debug)]
struct Node {
    bounds: LightBounds,
    /// Leaf: the light's index; inner: the index of the second child.
    index: u32,
    leaf: bool,
}

/// A BVH over emitters for importance-driven choice at a shading point.
#[derive(Clone, Debug)]
pub struct LightTree {
    nodes: Vec<Node>,
    /// Per light: its path from the root (bit i = 1: second child at depth i) and its depth;
    /// depth u8::MAX for a light of zero power, which is never chosen.
    trails: Vec<(u64, u8)>,
}

impl LightTree {
    /// The tree over lights with these bounds (index = light); None when no light has power.
    pub fn new(bounds: &[LightBounds]) -> Option<Self> {
        let mut order: Vec<u32> = (0..bounds.len() as u32).filter(|&i| bounds[i as usize].phi > 0.0).collect();
        if order.is_empty() {
            return None;
        }
        let mut tree =
            LightTree { nodes: Vec::with_capacity(2 * order.len()), trails: vec![(0, u8::MAX); bounds.len()] };
        tree.build(bounds, &mut order, 0, 0);
        Some(tree)
    }

    /// Builds the subtree over `order` (split at the median centroid along the longest axis of
    /// the centroids' box) at depth `depth` with trail `trail`; returns its bounds.
    fn build(&mut self, bounds: &[LightBounds], order: &mut [u32], trail: u64, depth: u32) -> LightBounds {
        let at = self.nodes.len();
        // Median splits keep the depth at ⌈log₂ n⌉ ≤ 32 for u32 light indices: trails fit a u64.
        if order.len() == 1 {
            let i = order[0] as usize;
            self.nodes.push(Node { bounds: bounds[i], index: order[0], leaf: true });
            self.trails[i] = (trail, depth as u8);
            return bounds[i];
        }
        let centroid = |i: u32| (bounds[i as usize].lo + bounds[i as usize].hi) * 0.5;
        let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for &i in order.iter() {
            lo = lo.min(centroid(i));
            hi = hi.max(centroid(i));
        }
        let ext = hi - lo;
        let axis = if ext.x >= ext.y && ext.x >= ext.z {
            0
        } else if ext.y >= ext.z {
            1
        } else {
            2
        };
        let mid = order.len() / 2;
        order.select_nth_unstable_by(mid, |&a, &b| centroid(a)[axis].total_cmp(&centroid(b)[axis]));
        self.nodes.push(Node { bounds: bounds[order[0] as usize], index: 0, leaf: false });
        let (left, right) = order.split_at_mut(mid);
        let bl = self.build(bounds, left, trail, depth + 1);
        self.nodes[at].index = self.nodes.len() as u32;
        let br = self.build(bounds, right, trail | (1u64 << depth), depth + 1);
        let b = bl.union(&br);
        self.nodes[at].bounds = b;
        b
    }

    /// The probability of the first child of inner node `at` at (p, n), or None when neither
    /// child can light the point.
    #[inline]
    fn first_probability(&self, at: usize, p: Vec3, n: Vec3) -> Option<f32> {
        let second = self.nodes[at].index as usize;
        let (a, b) = (self.nodes[at + 1].bounds.importance(p, n), self.nodes[second].bounds.importance(p, n));
        let sum = a + b;
        (sum > 0.0 && sum.is_finite()).then(|| a / sum)
    }

    /// Chooses a light for (p, n) with uniform `u` ∈ [0,1): (light, its probability, `u`
    /// rescaled to [0,1) within the chosen interval); None when no light can reach p.
    pub fn sample(&self, p: Vec3, n: Vec3, mut u: f32) -> Option<(usize, f32, f32)> {
        if self.nodes[0].bounds.importance(p, n) <= 0.0 {
            return None;
        }
        let (mut at, mut pmf) = (0usize, 1.0f32);
        while !self.nodes[at].leaf {
            let q = self.first_probability(at, p, n)?;
            if u < q {
                u = (u / q).min(ONE_MINUS_EPSILON);
                pmf *= q;
                at += 1;
            } else {
                u = ((u - q) / (1.0 - q)).min(ONE_MINUS_EPSILON);
                pmf *= 1.0 - q;
                at = self.nodes[at].index as usize;
            }
        }
        (pmf > 0.0).then_some((self.nodes[at].index as usize, pmf, u))
    }

    /// The probability [`LightTree::sample`] chooses `light` at (p, n).
    pub fn pmf(&self, light: usize, p: Vec3, n: Vec3) -> f32 {
        let Some(&(trail, depth)) = self.trails.get(light) else { return 0.0 };
        if depth == u8::MAX || self.nodes[0].bounds.importance(p, n) <= 0.0 {
            return 0.0;
        }
        let (mut at, mut pmf) = (0usize, 1.0f32);
        for level in 0..depth as u32 {
            let Some(q) = self.first_probability(at, p, n) else { return 0.0 };
            if trail & (1u64 << level) == 0 {
                pmf *= q;
                at += 1;
            } else {
                pmf *= 1.0 - q;
                at = self.nodes[at].index as usize;
            }
        }
        pmf
    }

    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        self.nodes.len() * std::mem::size_of::<Node>() + self.trails.len() * std::mem::size_of::<(u64, u8)>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::xorshift::XorShift64;

    /// `n` small triangles scattered in a box, facing various ways, of varied power.
    fn lights(n: usize, seed: u64) -> Vec<LightBounds> {
        let mut rng = XorShift64::new(seed);
        let mut r = || rng.next_f32();
        (0..n)
            .map(|_| {
                let c = Vec3::new(r() * 4.0 - 2.0, r() * 2.0 + 1.0, r() * 4.0 - 2.0);
                let a = Vec3::new(r() - 0.5, r() - 0.5, r() - 0.5) * 0.3;
                let b = Vec3::new(r() - 0.5, r() - 0.5, r() - 0.5) * 0.3;
                LightBounds::triangle(&[c, c + a, c + b], 0.1 + r())
            })
            .collect()
    }

    #[test]
    fn the_pmf_sums_to_one_and_matches_the_sampling_frequencies() {
        let bounds = lights(37, 5);
        let tree = LightTree::new(&bounds).expect("tree");
        let (p, n) = (Vec3::new(0.3, 0.0, -0.2), Vec3::Y);
        let pmf: Vec<f64> = (0..bounds.len()).map(|i| tree.pmf(i, p, n) as f64).collect();
        let total: f64 = pmf.iter().sum();
        assert!((total - 1.0).abs() < 1e-5, "Σ pmf = {total}");
        // Frequencies against the pmf, and each sample's pmf against the pmf of its light.
        let draws = 200_000;
        let mut counts = vec![0.0f64; bounds.len()];
        let mut rng = XorShift64::new(17);
        for _ in 0..draws {
            let (i, q, rest) = tree.sample(p, n, rng.next_f32()).expect("a light");
            assert_eq!(q, tree.pmf(i, p, n));
            assert!((0.0..1.0).contains(&rest));
            counts[i] += 1.0;
        }
        let expected = pmf.clone();
        let cfg = crate::sampling::chi2::ChiSquareConfig { samples: draws, ..Default::default() };
        let r = crate::sampling::chi2::test_counts(&counts, &expected, 0, None, &cfg);
        assert!(r.passed, "{r}");
        // And it can fail: the frequencies against the lights' power alone.
        let sum: f32 = bounds.iter().map(|b| b.phi).sum();
        let by_power: Vec<f64> = bounds.iter().map(|b| (b.phi / sum) as f64).collect();
        let r = crate::sampling::chi2::test_counts(&counts, &by_power, 0, None, &cfg);
        assert!(!r.passed, "the tree's choice is indistinguishable from power alone: {r}");
    }

    #[test]
    fn a_light_that_can_reach_the_point_has_a_positive_pmf() {
        // Every light facing the point from above it (within its emission hemisphere) and
        // with the point's normal towards it must keep a nonzero probability.
        let bounds = lights(200, 9);
        let tree = LightTree::new(&bounds).expect("tree");
        let (p, n) = (Vec3::new(0.0, -0.5, 0.0), Vec3::Y);
        for (i, b) in bounds.iter().enumerate() {
            let c = (b.lo + b.hi) * 0.5;
            if b.axis.dot(p - c) > 0.0 {
                assert!(tree.pmf(i, p, n) > 0.0, "light {i} facing the point has pmf 0");
            }
        }
    }
}
