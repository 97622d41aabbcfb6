//! The domains a chi-square test bins its samples over ([`Domain`]): the interval [0,1), the
//! square [0,1)², a spherical cap in (φ, 1 − cos θ) and the indices 0..n, each with the
//! composite Gauss–Legendre rule that integrates a density over its bins.

use std::f64::consts::PI;

use glam::{Vec2, Vec3};

use crate::sampling::warp::Frame;

/// A spherical cap {ω : 1 − ω·pole ≤ max_one_minus_cos} binned in (φ, 1 − cos θ) around `pole`;
/// `max_one_minus_cos` = 2 is the whole sphere. Zooming onto a narrow lobe keeps its bins
/// populated.
#[derive(Clone, Copy, Debug)]
pub struct SphereCap {
    /// Axis of the cap (unit).
    pub pole: Vec3,
    /// Extent in 1 − cos θ, in (0, 2].
    pub max_one_minus_cos: f64,
}

impl SphereCap {
    /// The whole sphere around +Z.
    pub const FULL: SphereCap = SphereCap { pole: Vec3::Z, max_one_minus_cos: 2.0 };
    /// The hemisphere about +Z (z ≥ 0); samples below it are unbinned.
    pub const HEMISPHERE: SphereCap = SphereCap { pole: Vec3::Z, max_one_minus_cos: 1.0 };
}

/// The unit interval [0,1), binned in `resolution.0` equal bins.
#[derive(Clone, Copy, Debug)]
pub struct Interval;

/// The unit square [0,1)², binned in `resolution` = (x, y) equal bins.
#[derive(Clone, Copy, Debug)]
pub struct Square;

/// The indices 0..n, one bin each; an index ≥ n is an invalid sample.
#[derive(Clone, Copy, Debug)]
pub struct Discrete(pub usize);

/// A domain of samples: how one is binned and how a density integrates over each bin.
pub trait Domain {
    /// A sample.
    type Point: Copy;
    /// The number of bins at `resolution`.
    fn bins(&self, resolution: (usize, usize)) -> usize;
    /// The bin of `p`: Ok(Some(bin)), Ok(None) outside the binned region (a cap's outside),
    /// or Err(why) for an invalid sample (not finite, out of range).
    fn bin(&self, p: Self::Point, resolution: (usize, usize)) -> Result<Option<usize>, String>;
    /// ∫ pdf over each bin, in bin order, by composite Gauss–Legendre with `q` sub-intervals
    /// per bin and axis (a discrete domain: the pmf itself).
    fn bin_integrals(&self, pdf: &dyn Fn(Self::Point) -> f64, resolution: (usize, usize), q: usize) -> Vec<f64>;
}

/// 5-point Gauss–Legendre nodes on [−1, 1] and their weights.
const GL_NODES: [(f64, f64); 5] = [
    (0.0, 0.568_888_888_888_888_9),
    (-0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (-0.906_179_845_938_664, 0.236_926_885_056_189_1),
    (0.906_179_845_938_664, 0.236_926_885_056_189_1),
];

/// Nodes and weights of composite 5-point Gauss–Legendre with q sub-intervals on [a, b].
/// Gauss rather than Simpson because every node is interior: a density that jumps exactly
/// on a bin edge (a hemisphere's horizon, a texel boundary) is integrated without the edge
/// value leaking into the neighbouring bin, and it is exact for polynomials of degree 9.
fn gauss_rule(a: f64, b: f64, q: usize) -> impl Iterator<Item = (f64, f64)> {
    let q = q.max(1);
    let h = (b - a) / q as f64;
    (0..q).flat_map(move |k| {
        let mid = a + h * (k as f64 + 0.5);
        GL_NODES.iter().map(move |&(x, w)| (mid + 0.5 * h * x, 0.5 * h * w))
    })
}

/// ∫∫ f over [x0,x1]×[y0,y1] by the tensor Gauss rule with q sub-intervals per axis.
fn quad_2d(f: &mut impl FnMut(f64, f64) -> f64, x: (f64, f64), y: (f64, f64), q: usize) -> f64 {
    let mut sum = 0.0;
    for (yy, wy) in gauss_rule(y.0, y.1, q) {
        for (xx, wx) in gauss_rule(x.0, x.1, q) {
            sum += wx * wy * f(xx, yy);
        }
    }
    sum
}

/// Direction at (φ, t = 1 − cos θ) in the frame of `pole`; sin θ = sqrt(t(2 − t)) keeps
/// precision near the pole.
fn cap_direction(frame: &Frame, phi: f64, t: f64) -> Vec3 {
    let sin_t = (t * (2.0 - t)).max(0.0).sqrt();
    let (s, c) = phi.sin_cos();
    let local = Vec3::new((sin_t * c) as f32, (sin_t * s) as f32, (1.0 - t) as f32);
    frame.to_world(local)
}

/// (φ ∈ [0,2π), 1 − cos θ) of direction v about the frame's pole, None if v is not finite or 0.
fn cap_coords(frame: &Frame, v: Vec3) -> Option<(f64, f64)> {
    let l = frame.to_local(v);
    let (x, y, z) = (l.x as f64, l.y as f64, l.z as f64);
    let len = (x * x + y * y + z * z).sqrt();
    if !len.is_finite() || len == 0.0 {
        return None;
    }
    // 1 − z/len, computed as (x² + y²)/(len (len + z)) in the upper half to avoid cancellation.
    let t = if z > 0.0 { (x * x + y * y) / (len * (len + z)) } else { 1.0 - z / len };
    let mut phi = y.atan2(x);
    if phi < 0.0 {
        phi += 2.0 * PI;
    }
    Some((phi.min(2.0 * PI * (1.0 - 1e-16)), t))
}

impl Domain for SphereCap {
    type Point = Vec3;

    fn bins(&self, res: (usize, usize)) -> usize {
        res.0.max(1) * res.1.max(1)
    }

    fn bin(&self, v: Vec3, res: (usize, usize)) -> Result<Option<usize>, String> {
        let (nphi, nt) = (res.0.max(1), res.1.max(1));
        let frame = Frame::from_z(self.pole.normalize());
        let tmax = self.max_one_minus_cos.clamp(1e-300, 2.0);
        let (phi, t) = cap_coords(&frame, v).ok_or_else(|| format!("direction {v:?}"))?;
        if t > tmax || (t == tmax && tmax < 2.0) {
            return Ok(None);
        }
        let i = ((phi / (2.0 * PI) * nphi as f64) as usize).min(nphi - 1);
        let j = ((t / tmax * nt as f64) as usize).min(nt - 1);
        Ok(Some(j * nphi + i))
    }

    /// Bins in (φ, 1 − cos θ) about the pole, row-major (t rows, φ columns), of equal solid angle.
    fn bin_integrals(&self, pdf: &dyn Fn(Vec3) -> f64, res: (usize, usize), q: usize) -> Vec<f64> {
        let frame = Frame::from_z(self.pole.normalize());
        let (nphi, nt) = (res.0.max(1), res.1.max(1));
        let tmax = self.max_one_minus_cos.clamp(1e-300, 2.0);
        let mut out = Vec::with_capacity(nphi * nt);
        let mut f = |phi: f64, t: f64| pdf(cap_direction(&frame, phi, t));
        for j in 0..nt {
            let t = (tmax * j as f64 / nt as f64, tmax * (j + 1) as f64 / nt as f64);
            for i in 0..nphi {
                let p = (2.0 * PI * i as f64 / nphi as f64, 2.0 * PI * (i + 1) as f64 / nphi as f64);
                out.push(quad_2d(&mut f, p, t, q));
            }
        }
        out
    }
}

impl Domain for Interval {
    type Point = f32;

    fn bins(&self, res: (usize, usize)) -> usize {
        res.0.max(1)
    }

    fn bin(&self, x: f32, res: (usize, usize)) -> Result<Option<usize>, String> {
        let n = res.0.max(1);
        if !x.is_finite() {
            return Err(format!("x = {x}"));
        }
        if !(0.0..1.0).contains(&x) {
            return Ok(None);
        }
        Ok(Some(((x as f64 * n as f64) as usize).min(n - 1)))
    }

    fn bin_integrals(&self, pdf: &dyn Fn(f32) -> f64, res: (usize, usize), q: usize) -> Vec<f64> {
        let n = res.0.max(1);
        (0..n)
            .map(|i| {
                let (a, b) = (i as f64 / n as f64, (i + 1) as f64 / n as f64);
                gauss_rule(a, b, q).map(|(x, w)| w * pdf(x as f32)).sum::<f64>()
            })
            .collect()
    }
}

impl Domain for Square {
    type Point = Vec2;

    fn bins(&self, res: (usize, usize)) -> usize {
        res.0.max(1) * res.1.max(1)
    }

    fn bin(&self, p: Vec2, res: (usize, usize)) -> Result<Option<usize>, String> {
        let (nx, ny) = (res.0.max(1), res.1.max(1));
        if !p.is_finite() {
            return Err(format!("point {p:?}"));
        }
        if !(0.0..1.0).contains(&p.x) || !(0.0..1.0).contains(&p.y) {
            return Ok(None);
        }
        let i = ((p.x as f64 * nx as f64) as usize).min(nx - 1);
        let j = ((p.y as f64 * ny as f64) as usize).min(ny - 1);
        Ok(Some(j * nx + i))
    }

    fn bin_integrals(&self, pdf: &dyn Fn(Vec2) -> f64, res: (usize, usize), q: usize) -> Vec<f64> {
        let (nx, ny) = (res.0.max(1), res.1.max(1));
        let mut f = |x: f64, y: f64| pdf(Vec2::new(x as f32, y as f32));
        let mut out = Vec::with_capacity(nx * ny);
        for j in 0..ny {
            let y = (j as f64 / ny as f64, (j + 1) as f64 / ny as f64);
            for i in 0..nx {
                let x = (i as f64 / nx as f64, (i + 1) as f64 / nx as f64);
                out.push(quad_2d(&mut f, x, y, q));
            }
        }
        out
    }
}

impl Domain for Discrete {
    type Point = usize;

    fn bins(&self, _: (usize, usize)) -> usize {
        self.0
    }

    fn bin(&self, i: usize, _: (usize, usize)) -> Result<Option<usize>, String> {
        if i < self.0 {
            Ok(Some(i))
        } else {
            Err(format!("index {i} >= {}", self.0))
        }
    }

    fn bin_integrals(&self, pmf: &dyn Fn(usize) -> f64, _: (usize, usize), _: usize) -> Vec<f64> {
        (0..self.0).map(pmf).collect()
    }
}
