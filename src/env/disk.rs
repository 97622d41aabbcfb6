//! Geometry of a square texel clipped by the angular map's disk, in texel units centred on the
//! disk: area (closed form), uniform sampling of the clipped region (exact, by inverting the area
//! swept column by column) and quadrature of a function over it.
//!
//! The region is {(x, y) : x ∈ [x0, x1], y ∈ [y0, y1], x² + y² ≤ r²}. Column by column it is the
//! interval [lo(x), hi(x)] with lo = max(y0, −h(x)), hi = min(y1, h(x)), h = √(r² − x²); the
//! breakpoints where lo or hi switch branch split [x0, x1] into pieces on which both are fixed.

/// Which function bounds a column on one side within a piece.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Bound {
    /// The texel's edge, a constant y.
    Edge(f64),
    /// The circle, ±h(x) (the sign is the field).
    Circle(f64),
}

impl Bound {
    fn at(self, x: f64, r: f64) -> f64 {
        match self {
            Bound::Edge(y) => y,
            Bound::Circle(s) => s * (r * r - x * x).max(0.0).sqrt(),
        }
    }
    /// ∫ₐᵇ of the bound.
    fn integral(self, a: f64, b: f64, r: f64) -> f64 {
        match self {
            Bound::Edge(y) => y * (b - a),
            Bound::Circle(s) => s * (circle_antiderivative(b, r) - circle_antiderivative(a, r)),
        }
    }
}

/// ∫ √(r² − t²) dt = (t √(r² − t²) + r² asin(t/r)) / 2.
fn circle_antiderivative(t: f64, r: f64) -> f64 {
    let t = t.clamp(-r, r);
    0.5 * (t * (r * r - t * t).max(0.0).sqrt() + r * r * (t / r).asin())
}

/// A piece [a, b] of the x-range with fixed lower and upper bounds and its area.
#[derive(Clone, Copy, Debug)]
struct Piece {
    a: f64,
    b: f64,
    lo: Bound,
    hi: Bound,
    area: f64,
}

impl Piece {
    /// Area of the piece's part with x ∈ [a, t].
    fn area_to(&self, t: f64, r: f64) -> f64 {
        (self.hi.integral(self.a, t, r) - self.lo.integral(self.a, t, r)).max(0.0)
    }
}

/// A texel [x0, x1] × [y0, y1] clipped by the disk of radius r about the origin.
#[derive(Clone, Debug)]
pub(crate) struct ClippedTexel {
    r: f64,
    /// The first `count` are the pieces, left to right; fixed-size so that a look-up at the
    /// rim allocates nothing.
    pieces: [Piece; MAX_PIECES],
    count: usize,
    area: f64,
}

/// Cuts are the x-range's two ends and ±t for each of the two edges: at most 6, so 5 pieces.
const MAX_PIECES: usize = 5;

/// Whether the whole texel lies in the disk (its farthest corner does).
pub(crate) fn texel_inside(x0: f64, x1: f64, y0: f64, y1: f64, r: f64) -> bool {
    let fx = x0.abs().max(x1.abs());
    let fy = y0.abs().max(y1.abs());
    fx * fx + fy * fy <= r * r
}

/// Whether the texel misses the disk's interior (its nearest point is on or beyond the rim).
pub(crate) fn texel_outside(x0: f64, x1: f64, y0: f64, y1: f64, r: f64) -> bool {
    let nx = if x0 > 0.0 {
        x0
    } else if x1 < 0.0 {
        -x1
    } else {
        0.0
    };
    let ny = if y0 > 0.0 {
        y0
    } else if y1 < 0.0 {
        -y1
    } else {
        0.0
    };
    nx * nx + ny * ny >= r * r
}

impl ClippedTexel {
    /// Splits the texel's x-range at the points where a column's bounds change branch.
    pub(crate) fn new(x0: f64, x1: f64, y0: f64, y1: f64, r: f64) -> Self {
        let (a0, b0) = (x0.max(-r), x1.min(r));
        let mut cuts = [a0, b0, 0.0, 0.0, 0.0, 0.0];
        // A texel beside the disk has a0 > b0 and no piece.
        let mut n = if a0 <= b0 { 2 } else { 0 };
        for y in [y0, y1] {
            // |y| = r (a tangent) still needs its cut at t = 0, or a piece's midpoint could sit
            // exactly on the tangent point and pick the wrong bound.
            if y.abs() <= r {
                let t = (r * r - y * y).sqrt();
                for c in [t, -t] {
                    if c >= a0 && c <= b0 {
                        cuts[n] = c;
                        n += 1;
                    }
                }
            }
        }
        let cuts = &mut cuts[..n];
        cuts.sort_by(f64::total_cmp);
        let empty = Piece { a: 0.0, b: 0.0, lo: Bound::Edge(0.0), hi: Bound::Edge(0.0), area: 0.0 };
        let (mut pieces, mut count) = ([empty; MAX_PIECES], 0);
        let mut area = 0.0;
        // Equal neighbouring cuts give an empty window, which the `b <= a` test skips.
        for w in cuts.windows(2) {
            let (a, b) = (w[0], w[1]);
            if b <= a {
                continue;
            }
            let m = 0.5 * (a + b);
            let h = (r * r - m * m).max(0.0).sqrt();
            let hi = if y1 <= h { Bound::Edge(y1) } else { Bound::Circle(1.0) };
            let lo = if y0 >= -h { Bound::Edge(y0) } else { Bound::Circle(-1.0) };
            // Between breakpoints hi − lo keeps its sign, so the midpoint decides emptiness.
            if hi.at(m, r) <= lo.at(m, r) {
                continue;
            }
            let mut p = Piece { a, b, lo, hi, area: 0.0 };
            p.area = p.area_to(b, r);
            area += p.area;
            pieces[count] = p;
            count += 1;
        }
        ClippedTexel { r, pieces, count, area }
    }

    /// Area of texel ∩ disk (texel units²).
    pub(crate) fn area(&self) -> f64 {
        self.area
    }

    /// Maps (s, t) ∈ [0,1)² to a point of the clipped region with uniform density 1/area:
    /// x inverts the swept area s·area (bisection), then y = lo(x) + t (hi(x) − lo(x)).
    pub(crate) fn sample(&self, s: f64, t: f64) -> Option<(f64, f64)> {
        let r = self.r;
        let mut target = s.clamp(0.0, 1.0) * self.area;
        let last = self.count.checked_sub(1)?;
        for (i, p) in self.pieces[..self.count].iter().enumerate() {
            if target > p.area && i < last {
                target -= p.area;
                continue;
            }
            let target = target.min(p.area);
            let (mut lo, mut hi) = (p.a, p.b);
            // 60 halvings take an interval of at most one texel below f64 resolution.
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if p.area_to(mid, r) < target {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let x = 0.5 * (lo + hi);
            let (ylo, yhi) = (p.lo.at(x, r), p.hi.at(x, r));
            let y = ylo + t.clamp(0.0, 1.0) * (yhi - ylo).max(0.0);
            return Some((x, y));
        }
        None
    }

    /// ∫ f over the clipped region by Gauss–Legendre (2·4 × 4 nodes per piece; each column's own
    /// y-range), for texel solid angles whose exactness does not matter (sampling weights).
    ///
    /// x = a + (b − a)(3s² − 2s³) clusters the nodes at the piece's ends, where a column's height
    /// can behave like √(r − |x|) (the circle's vertical tangent) and plain Gauss–Legendre is poor.
    pub(crate) fn integrate(&self, f: impl Fn(f64, f64) -> f64) -> f64 {
        let mut sum = 0.0;
        for p in &self.pieces[..self.count] {
            let len = p.b - p.a;
            // Two halves of s ∈ [0, 1], 4 nodes each.
            for half in [0.0, 0.5] {
                for (xi, wx) in GAUSS4 {
                    let s = half + 0.25 * (xi + 1.0);
                    let x = p.a + len * s * s * (3.0 - 2.0 * s);
                    let dx = len * 6.0 * s * (1.0 - s) * 0.25 * wx;
                    let (ylo, yhi) = (p.lo.at(x, self.r), p.hi.at(x, self.r));
                    let (hy, cy) = (0.5 * (yhi - ylo).max(0.0), 0.5 * (ylo + yhi));
                    for (yi, wy) in GAUSS4 {
                        sum += dx * wy * hy * f(x, cy + hy * yi);
                    }
                }
            }
        }
        sum
    }
}

/// Gauss–Legendre nodes and weights of order 4 on [−1, 1].
pub(crate) const GAUSS4: [(f64, f64); 4] = [
    (-0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
    (-0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn areas_sum_to_the_disk() {
        for n in [1usize, 2, 3, 7, 16, 101] {
            let r = n as f64 / 2.0;
            let mut total = 0.0;
            for y in 0..n {
                for x in 0..n {
                    let (x0, y0) = (x as f64 - r, y as f64 - r);
                    let c = ClippedTexel::new(x0, x0 + 1.0, y0, y0 + 1.0, r);
                    if texel_inside(x0, x0 + 1.0, y0, y0 + 1.0, r) {
                        assert!((c.area() - 1.0).abs() < 1e-12);
                    }
                    if texel_outside(x0, x0 + 1.0, y0, y0 + 1.0, r) {
                        assert!(c.area() < 1e-12);
                    }
                    total += c.area();
                }
            }
            let disk = std::f64::consts::PI * r * r;
            assert!((total - disk).abs() < 1e-9 * disk, "n {n}: {total} vs {disk}");
        }
    }

    #[test]
    fn samples_stay_inside_and_quadrature_matches_area() {
        let r = 2.5;
        for (x0, y0) in [(1.0, 1.0), (2.0, -0.5), (-2.5, -0.5), (1.5, 1.5), (-0.5, 2.0)] {
            let c = ClippedTexel::new(x0, x0 + 1.0, y0, y0 + 1.0, r);
            let q = c.integrate(|_, _| 1.0);
            assert!((q - c.area()).abs() < 1e-4 * c.area().max(1e-9), "{q} vs {}", c.area());
            // A uniform sample's mean x must match the region's centroid computed by quadrature.
            let cx = c.integrate(|x, _| x) / c.area();
            let n = 64;
            let mut mean = 0.0;
            for i in 0..n {
                for j in 0..n {
                    let s = (i as f64 + 0.5) / n as f64;
                    let t = (j as f64 + 0.5) / n as f64;
                    let (x, y) = c.sample(s, t).unwrap_or((f64::NAN, f64::NAN));
                    assert!(x * x + y * y <= r * r * (1.0 + 1e-12), "({x}, {y}) outside");
                    assert!((x0..=x0 + 1.0).contains(&x) && (y0..=y0 + 1.0).contains(&y));
                    mean += x;
                }
            }
            mean /= (n * n) as f64;
            assert!((mean - cx).abs() < 1e-3, "texel ({x0},{y0}): mean x {mean} vs {cx}");
        }
    }
}
