//! How radiance is read from a map's texels (`--env-filter`, SPEC section 3), and the texel
//! luminances that the sampling distributions are built from so that they cover what is read.
//!
//! `nearest` reads the texel a direction falls in: the map is the piecewise-constant function
//! its distribution is built from. `bilinear` interpolates between texel centres: a point at
//! offset (ox, oy) ∈ [−½, ½]² from its texel's centre mixes that texel, its neighbour towards
//! the point in x, in y and diagonally with weights (1−|ox|)(1−|oy|), |ox|(1−|oy|), (1−|ox|)|oy|,
//! |ox||oy|. The neighbours are [`Layout::neighbour`]'s: periodic across the lat-long seam,
//! clamped at the poles, across cube-face edges, inside the angular disk. Where a neighbour is
//! missing (outside the disk; the diagonal at a cube corner, where three faces meet) the weights
//! of the others are renormalised, so the function stays a convex mix of texels that are read
//! (at the cube corner itself, the three corner texels in equal parts, from every face).
//!
//! The distributions stay piecewise constant over texels and their pdf is that of what is
//! sampled, so radiance/pdf is unbiased whatever the weights, *provided* every direction with
//! radiance > 0 has pdf > 0. Under `bilinear` a black texel beside a bright one has radiance > 0
//! near their shared edge, so plain texel luminances would leave it unsampled and bias `env`.
//! Each texel is therefore weighted by the **mean of the bilinear luminance over the texel**
//! ([`texel_luminances`]), times its solid angle as before. The mean is > 0 wherever the
//! function is > 0 anywhere in the texel (it is a mix of the same texels with positive weights),
//! so the support is covered; and being the texel's own integral of what is read (up to the
//! Jacobian's variation across it), it keeps radiance/pdf nearly constant within each texel:
//! the lowest variance of the choices for a smooth map (a max over the 3×3 neighbourhood would
//! also cover the support but spreads samples around every bright texel).
//!
//! A lat-long texel goes one step further: its light samples are placed inside it in proportion
//! to the interpolation itself ([`latlong_quadrants`], sampled by
//! [`crate::sampling::bilinear::Quadrants`]), so radiance/pdf is constant in luminance within
//! it too; its weight is then that placement's exact integral. Cube and angular texels keep the
//! uniform placement (their Jacobians vary across a texel anyway, and rim texels are clipped).

use super::latlong::LatLong;
use super::mapping::Layout;
use super::texel::TexelPoint;
use crate::sampling::bilinear::Quadrants;
use crate::Rgb;

/// How radiance is looked up in an environment map (`--env-filter`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, clap::ValueEnum)]
pub enum Filter {
    /// Interpolate between the four nearest texel centres (seam, poles, cube edges and the
    /// angular disk handled).
    #[default]
    Bilinear,
    /// The texel containing the point: the piecewise-constant map (exact references use it).
    Nearest,
}

crate::choice::named_choice!(Filter, "environment filter");

/// The four taps of a bilinear look-up at `p`: (dx, dy) offsets from p's texel and their
/// weights, the texel itself first.
#[inline]
pub(super) fn taps(p: TexelPoint) -> [(i32, i32, f32); 4] {
    let (ox, oy) = (p.fx - 0.5, p.fy - 0.5);
    let (sx, sy) = (if ox < 0.0 { -1 } else { 1 }, if oy < 0.0 { -1 } else { 1 });
    let (ax, ay) = (ox.abs(), oy.abs());
    [(0, 0, (1.0 - ax) * (1.0 - ay)), (sx, 0, ax * (1.0 - ay)), (0, sy, (1.0 - ax) * ay), (sx, sy, ax * ay)]
}

/// The bilinear interpolation at `p` of `value` (of a texel's row-major index) over a `width`
/// wide image laid out as `layout`, missing neighbours' weights renormalised away.
#[inline]
pub(super) fn bilinear<T>(layout: &Layout, width: usize, p: TexelPoint, value: impl Fn(usize) -> T) -> T
where
    T: std::ops::Mul<f32, Output = T> + std::ops::Add<Output = T>,
{
    let [own, rest @ ..] = taps(p);
    let mut sum = value(p.y * width + p.x) * own.2;
    let (mut weight, mut missing) = (own.2, false);
    for (dx, dy, w) in rest {
        // A zero weight needs no neighbour (and on a texel's centre lines, may have none).
        if w == 0.0 {
            continue;
        }
        match layout.neighbour(p.x, p.y, dx, dy) {
            Some((x, y)) => {
                sum = sum + value(y * width + x) * w;
                weight += w;
            }
            None => missing = true,
        }
    }
    if missing {
        sum * (1.0 / weight)
    } else {
        sum
    }
}

/// The radiance at `p` of `texels` (row-major) read with `filter`.
#[inline]
pub(super) fn radiance(
    filter: Filter,
    layout: &Layout,
    width: usize,
    p: TexelPoint,
    texel: impl Fn(usize) -> Rgb,
) -> Rgb {
    match filter {
        Filter::Nearest => texel(p.y * width + p.x),
        Filter::Bilinear => bilinear(layout, width, p, texel),
    }
}

/// Each texel's luminance as the sampling distributions weigh it (row-major), from the texels'
/// own luminances `lum`: `nearest`, `lum` itself; `bilinear`, the mean of the bilinear
/// luminance over the texel (see the module's comment for why).
///
/// Over each quarter of a texel the bilinear function mixes the texel and its three
/// neighbours towards that quarter; its mean there is 9/16 of the texel, 3/16 of each side
/// neighbour and 1/16 of the diagonal one (the means of (1−t)(1−s), t(1−s), … over [0,½]²).
/// The texel's mean is the average of its quarters' (on a full grid, the separable kernel
/// [⅛ ¾ ⅛]²). Where a neighbour is missing the quarter's kernel is renormalised over the
/// others, as the look-up renormalises its weights: then the mean is approximate, but it is
/// still a positive mix of every texel the look-up can read in the texel.
///
/// A lat-long texel's mean is that of [`latlong_quadrants`] instead: the same where the texel's
/// centre line in θ is its middle in cos θ, and the exact integral of the density its light
/// samples are placed with.
pub(super) fn texel_luminances(filter: Filter, layout: &Layout, width: usize, height: usize, lum: &[f64]) -> Vec<f64> {
    if filter == Filter::Nearest {
        return lum.to_vec();
    }
    if let Layout::LatLong(rows) = layout {
        let (w, h) = (width, height);
        return (0..w * h)
            .map(|i| latlong_quadrants(rows, w, i % w, i / w, |j| lum[j] as f32).integral() as f64)
            .collect();
    }
    let mut out = vec![0.0; width * height];
    for y in 0..height {
        for x in 0..width {
            let mut texel = 0.0;
            for (sx, sy) in [(-1, -1), (1, -1), (-1, 1), (1, 1)] {
                let (mut sum, mut weight) = (lum[y * width + x] * 9.0, 9.0);
                for (dx, dy, k) in [(sx, 0, 3.0), (0, sy, 3.0), (sx, sy, 1.0)] {
                    if let Some((nx, ny)) = layout.neighbour(x, y, dx, dy) {
                        sum += lum[ny * width + nx] * k;
                        weight += k;
                    }
                }
                texel += sum / weight;
            }
            out[y * width + x] = texel / 4.0;
        }
    }
    out
}

/// The bilinear luminance over texel (x, y) of a `width`-wide lat-long image as [`Quadrants`] in
/// the texel's in-texel coordinates ([`LatLong::point_in_texel`]: x along φ, y along cos θ):
/// its values at the texel's corners, edge midpoints and centre, which the interpolation
/// mixes from the 3×3 texels around it (`lum` of a row-major index), the middle row of nodes on
/// the row's centre line in θ. Over each quarter the look-up is bilinear in (φ, θ), so the
/// nodes are exact and in between `Quadrants` differs from it only by θ's curvature against
/// cos θ across one row.
pub(super) fn latlong_quadrants(
    rows: &LatLong,
    width: usize,
    x: usize,
    y: usize,
    lum: impl Fn(usize) -> f32,
) -> Quadrants {
    let l = |dx: i32, dy: i32| {
        let (nx, ny) = rows.neighbour(x, y, dx, dy);
        lum(ny * width + nx)
    };
    let c = l(0, 0);
    let (w, e, n, s) = (l(-1, 0), l(1, 0), l(0, -1), l(0, 1));
    let corner = |a: f32, b: f32, d: f32| 0.25 * (c + a + b + d);
    Quadrants {
        n: [
            [corner(w, n, l(-1, -1)), 0.5 * (c + n), corner(e, n, l(1, -1))],
            [0.5 * (c + w), c, 0.5 * (c + e)],
            [corner(w, s, l(-1, 1)), 0.5 * (c + s), corner(e, s, l(1, 1))],
        ],
        m: rows.row_mid(y),
    }
}
