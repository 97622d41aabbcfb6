//! A density on the unit square that is bilinear over each of four cells: the shape of a
//! bilinear filter's value inside one texel, so that a point can be placed in a texel in
//! proportion to what a bilinear look-up reads there (the environment's `--env-filter
//! bilinear` light samples).
//!
//! Inside a texel the interpolation between texel centres is bilinear over each quarter, with
//! kinks along the texel's centre lines. [`Quadrants`] is that function: node values at
//! x ∈ {0, ½, 1} × y ∈ {0, m, 1}, bilinear in between. The middle row of nodes sits at `m`
//! rather than ½ so that a lat-long texel, whose points are placed with cos θ uniform, can put
//! it at the texel's centre in θ. Sampling inverts the marginal in x (piecewise linear, two
//! pieces) and then the conditional in y at that x (piecewise linear, two pieces), each piece
//! by [`sample_linear`]: exact, with no rejection and no table.

use glam::Vec2;

use super::ONE_MINUS_EPSILON;

/// x ∈ [0,1) with density ∝ (1 − x)·a + x·b (a, b ≥ 0), from a uniform u ∈ [0,1): the root of
/// the CDF's quadratic in the form u(a + b) / (a + √((1 − u)a² + u b²)), which cannot cancel.
/// Uniform when a + b = 0.
#[inline]
pub fn sample_linear(u: f32, a: f32, b: f32) -> f32 {
    let sum = a + b;
    if sum <= 0.0 {
        return u;
    }
    let x = u * sum / (a + ((1.0 - u) * a * a + u * b * b).sqrt());
    x.min(ONE_MINUS_EPSILON)
}

/// The density of [`sample_linear`] at x ∈ [0,1]: 2((1 − x)a + x b)/(a + b) (1 when a + b = 0).
#[inline]
pub fn linear_pdf(x: f32, a: f32, b: f32) -> f32 {
    let sum = a + b;
    if sum <= 0.0 {
        return 1.0;
    }
    2.0 * ((1.0 - x) * a + x * b) / sum
}

/// Bilinear interpolation of corner values v00 (at t = s = 0), v10 (t = 1), v01 (s = 1), v11.
#[inline]
pub fn bilerp(v00: f32, v10: f32, v01: f32, v11: f32, t: f32, s: f32) -> f32 {
    (1.0 - s) * ((1.0 - t) * v00 + t * v10) + s * ((1.0 - t) * v01 + t * v11)
}

/// Which of two pieces of masses `a` and `b` a uniform `u` ∈ [0,1) falls in, and u rescaled to
/// [0,1) within it: (false, u·(a+b)/a) below a, else (true, (u·(a+b) − a)/b). A piece of mass
/// 0 is never chosen (both 0: the first, u unchanged).
#[inline]
fn split(u: f32, a: f32, b: f32) -> (bool, f32) {
    if a + b <= 0.0 {
        return (false, u);
    }
    let t = u * (a + b);
    if t < a || b <= 0.0 {
        (false, (t / a).min(ONE_MINUS_EPSILON))
    } else {
        (true, ((t - a) / b).clamp(0.0, ONE_MINUS_EPSILON))
    }
}

/// q(x, y) on [0,1]², bilinear over the four cells cut at x = ½ and y = `m`, through the node
/// values `n[j][i]` at x = (0, ½, 1)[i], y = (0, m, 1)[j]; all values ≥ 0. As a density it is
/// q / ∫q ([`Quadrants::pdf`]), drawn by [`Quadrants::sample`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quadrants {
    /// Node values, row by row (y), each row in x order.
    pub n: [[f32; 3]; 3],
    /// The y of the middle row of nodes, in (0, 1).
    pub m: f32,
}

impl Quadrants {
    /// The integrals over y of q at the three node columns x = 0, ½, 1: the marginal in x,
    /// piecewise linear between them.
    #[inline]
    fn columns(&self) -> [f32; 3] {
        let (m, n) = (self.m, &self.n);
        std::array::from_fn(|i| 0.5 * (m * (n[0][i] + n[1][i]) + (1.0 - m) * (n[1][i] + n[2][i])))
    }

    /// ∫ q over [0,1]² (exact: each cell's mean is the mean of its four corners).
    #[inline]
    pub fn integral(&self) -> f32 {
        let c = self.columns();
        0.25 * (c[0] + 2.0 * c[1] + c[2])
    }

    /// q at `p` ∈ [0,1]².
    #[inline]
    pub fn value(&self, p: Vec2) -> f32 {
        let (i, t) = if p.x < 0.5 { (0, 2.0 * p.x) } else { (1, 2.0 * p.x - 1.0) };
        let (j, s) = if p.y < self.m { (0, p.y / self.m) } else { (1, (p.y - self.m) / (1.0 - self.m)) };
        let n = &self.n;
        bilerp(n[j][i], n[j][i + 1], n[j + 1][i], n[j + 1][i + 1], t, s)
    }

    /// The density q(p)/∫q at `p` (0 where ∫q = 0).
    #[inline]
    pub fn pdf(&self, p: Vec2) -> f32 {
        let total = self.integral();
        if total > 0.0 {
            self.value(p) / total
        } else {
            0.0
        }
    }

    /// A point of [0,1)² with density [`Quadrants::pdf`] from uniforms `u` ∈ [0,1)²: x from the
    /// marginal, then y from the conditional at x (uniform where ∫q = 0).
    #[inline]
    pub fn sample(&self, u: Vec2) -> Vec2 {
        let c = self.columns();
        let (right, ux) = split(u.x, c[0] + c[1], c[1] + c[2]);
        let i = right as usize;
        let t = sample_linear(ux, c[i], c[i + 1]);
        let x = 0.5 * (i as f32 + t);
        let at = |j: usize| (1.0 - t) * self.n[j][i] + t * self.n[j][i + 1];
        let (v0, v1, v2) = (at(0), at(1), at(2));
        let m = self.m;
        let (below, uy) = split(u.y, m * (v0 + v1), (1.0 - m) * (v1 + v2));
        let y = if below { m + (1.0 - m) * sample_linear(uy, v1, v2) } else { m * sample_linear(uy, v0, v1) };
        Vec2::new(x, y.min(ONE_MINUS_EPSILON))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::chi2::{self, ChiSquareConfig, Interval, Square};
    use crate::sampling::xorshift::XorShift64;

    /// Node grids of every shape that matters: a bright corner, edge and centre, a ramp, a
    /// zero column, one lit node, a constant, and the middle row off centre and near the edges.
    fn cases() -> Vec<Quadrants> {
        let mut out = vec![
            Quadrants { n: [[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]], m: 0.5 },
            Quadrants { n: [[8.0, 4.0, 0.5], [4.0, 2.0, 0.5], [0.5, 0.5, 0.5]], m: 0.5 },
            Quadrants { n: [[0.0, 0.0, 3.0], [0.0, 0.0, 3.0], [0.0, 0.0, 3.0]], m: 0.3 },
            Quadrants { n: [[1.0, 1.0, 1.0], [1.0, 1.0, 1.0], [1.0, 1.0, 1.0]], m: 0.7 },
            Quadrants { n: [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 5.0]], m: 0.25 },
            Quadrants { n: [[2.0, 0.1, 2.0], [0.1, 9.0, 0.1], [2.0, 0.1, 2.0]], m: 0.08 },
        ];
        let mut rng = XorShift64::new(7);
        for _ in 0..4 {
            let n = std::array::from_fn(|_| std::array::from_fn(|_| rng.next_f32() * rng.next_f32() * 10.0));
            out.push(Quadrants { n, m: 0.1 + 0.8 * rng.next_f32() });
        }
        out
    }

    #[test]
    fn chi2_linear() {
        let ab = [(0.0, 1.0), (1.0, 0.0), (2.0, 3.0), (5.0, 5.0), (0.0, 0.0), (1e-3, 10.0)];
        for &(a, b) in &ab {
            let c =
                ChiSquareConfig { samples: 200_000, resolution: (40, 1), num_tests: ab.len(), ..Default::default() };
            let r = chi2::test(&Interval, |u| Some(sample_linear(u.x, a, b)), |x: f32| linear_pdf(x, a, b), &c);
            assert!(r.passed, "a {a} b {b}: {r}");
            assert!((r.pdf_integral - 1.0).abs() < 1e-4, "{r}");
        }
    }

    #[test]
    fn chi2_quadrants() {
        // Bins of 1/20: the kinks at x = ½ fall on a bin edge, those at y = m inside bins, where
        // 8 Gauss–Legendre sub-intervals per bin integrate the pdf's kink to well below the noise.
        let cases = cases();
        for (k, q) in cases.iter().enumerate() {
            let c = ChiSquareConfig {
                samples: 400_000,
                seed: 90 + k as u64,
                resolution: (20, 20),
                num_tests: cases.len(),
                quadrature: 8,
                ..Default::default()
            };
            let r = chi2::test(&Square, |u| Some(q.sample(Vec2::new(u.x, u.y))), |p: Vec2| q.pdf(p), &c);
            assert!(r.passed, "{q:?}: {r}");
            assert!((r.pdf_integral - 1.0).abs() < 1e-4, "{q:?}: {r}");
        }
    }

    #[test]
    fn samples_never_land_where_the_value_is_zero() {
        // Bins cannot see a sample on a zero set of measure > 0 inside a lit bin's neighbour
        // (the zero column, the lone lit node): every sample must have q > 0 where it lands.
        let mut rng = XorShift64::new(11);
        for q in cases() {
            let total = q.integral();
            assert!(total > 0.0, "{q:?}");
            for _ in 0..20_000 {
                let p = q.sample(Vec2::new(rng.next_f32(), rng.next_f32()));
                assert!((0.0..1.0).contains(&p.x) && (0.0..1.0).contains(&p.y), "{q:?}: {p}");
                assert!(q.value(p) > 0.0 || total == 0.0, "{q:?}: q({p}) = 0");
            }
        }
    }

    #[test]
    fn integral_is_the_cells_corner_means() {
        // Independently of `columns`: each cell's area times the mean of its four corners.
        for q in cases() {
            let (m, n) = (q.m, &q.n);
            let cell = |i: usize, j: usize| (n[j][i] + n[j][i + 1] + n[j + 1][i] + n[j + 1][i + 1]) / 4.0;
            let want = 0.5 * m * (cell(0, 0) + cell(1, 0)) + 0.5 * (1.0 - m) * (cell(0, 1) + cell(1, 1));
            assert!((q.integral() - want).abs() <= 1e-5 * want.max(1.0), "{q:?}");
        }
    }
}
