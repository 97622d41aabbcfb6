//! The cube mapping (SPEC section 3): one image in a horizontal cross, 4 × 3 faces of side
//! S = H/3 = W/4, each seen from inside the cube. Middle row −X, −Z, +X, +Z; +Y above −Z; −Y
//! below. A direction's largest component picks the face, and its face coordinates (a, b) ∈
//! [−1,1]² (a right, b up) are −Z: (x, y)/|z|; +X: (z, y)/|x|; +Z: (−x, y)/|z|; −X: (−z, y)/|x|;
//! +Y: (x, z)/|y|; −Y: (x, −z)/|y|. Solid angle per unit (a,b): (1 + a² + b²)^(−3/2).
//!
//! Within a texel, points are uniform in the image. Texels outside the cross are never read or
//! sampled.

use glam::{Vec2, Vec3};

use super::texel::TexelPoint;

/// A face of the horizontal cross.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Face {
    NegX,
    NegZ,
    PosX,
    PosZ,
    PosY,
    NegY,
}

impl Face {
    /// The face in cross cell (column, row) of the 4×3 grid, or `None` for an empty cell.
    fn at(col: f64, row: f64) -> Option<Face> {
        match (col as i64, row as i64) {
            _ if col < 0.0 || row < 0.0 => None,
            (0, 1) => Some(Face::NegX),
            (1, 1) => Some(Face::NegZ),
            (2, 1) => Some(Face::PosX),
            (3, 1) => Some(Face::PosZ),
            (1, 0) => Some(Face::PosY),
            (1, 2) => Some(Face::NegY),
            _ => None,
        }
    }

    /// The face at face-grid cell (column, row), for texel indices.
    pub(crate) fn at_cell(col: usize, row: usize) -> Option<Face> {
        Face::at(col as f64, row as f64)
    }

    /// (column, row) of this face in the 4×3 grid.
    pub(crate) fn cell(self) -> (usize, usize) {
        match self {
            Face::NegX => (0, 1),
            Face::NegZ => (1, 1),
            Face::PosX => (2, 1),
            Face::PosZ => (3, 1),
            Face::PosY => (1, 0),
            Face::NegY => (1, 2),
        }
    }

    /// Unit direction at face coordinates (a, b) ∈ [−1,1]², inverting SPEC's face table.
    pub(crate) fn ab_to_dir(self, a: f64, b: f64) -> Vec3 {
        let (x, y, z) = match self {
            Face::NegZ => (a, b, -1.0),
            Face::PosX => (1.0, b, a),
            Face::PosZ => (-a, b, 1.0),
            Face::NegX => (-1.0, b, -a),
            Face::PosY => (a, 1.0, b),
            Face::NegY => (a, -1.0, -b),
        };
        let n = (x * x + y * y + z * z).sqrt();
        Vec3::new((x / n) as f32, (y / n) as f32, (z / n) as f32)
    }

    /// Whole-image uv of face coordinates (a, b), kept strictly inside this face's cell so that
    /// `uv_to_dir` finds the same face even on an edge shared with an empty cell.
    fn ab_to_uv(self, a: f64, b: f64) -> Vec2 {
        let (col, row) = self.cell();
        let fa = ((a + 1.0) * 0.5).clamp(0.0, 1.0);
        let fb = ((1.0 - b) * 0.5).clamp(0.0, 1.0);
        let mut u = ((col as f64 + fa) / 4.0) as f32;
        let mut v = ((row as f64 + fb) / 3.0) as f32;
        // Rounding may land on the next cell's boundary: step back one ulp at a time (at most a few).
        while (u as f64 * 4.0).floor() > col as f64 {
            u = f32::from_bits(u.to_bits() - 1);
        }
        while (v as f64 * 3.0).floor() > row as f64 {
            v = f32::from_bits(v.to_bits() - 1);
        }
        while (v as f64 * 3.0).floor() < row as f64 {
            v = f32::from_bits(v.to_bits() + 1);
        }
        Vec2::new(u, v)
    }
}

/// Face coordinates (a, b) of the point at fraction (s, t) ∈ [0,1]² across a face from its
/// top-left corner (s right, t down): a = 2s − 1, b = 1 − 2t.
#[inline]
fn ab(s: f64, t: f64) -> (f64, f64) {
    (2.0 * s - 1.0, 1.0 - 2.0 * t)
}

/// The face a direction hits (largest |component|; ties go X, then Y, then Z) and its (a, b).
pub(crate) fn face_of(d: Vec3) -> (Face, f64, f64) {
    let (x, y, z) = (d.x as f64, d.y as f64, d.z as f64);
    let (ax, ay, az) = (x.abs(), y.abs(), z.abs());
    // A zero or NaN direction has no face; −Z's centre is as good an answer as any.
    let largest = ax.max(ay).max(az);
    if largest.is_nan() || largest <= 0.0 {
        return (Face::NegZ, 0.0, 0.0);
    }
    let (face, a, b) = if ax >= ay && ax >= az {
        if x > 0.0 {
            (Face::PosX, z / ax, y / ax)
        } else {
            (Face::NegX, -z / ax, y / ax)
        }
    } else if ay >= az {
        if y > 0.0 {
            (Face::PosY, x / ay, z / ay)
        } else {
            (Face::NegY, x / ay, -z / ay)
        }
    } else if z < 0.0 {
        (Face::NegZ, x / az, y / az)
    } else {
        (Face::PosZ, -x / az, y / az)
    };
    (face, a.clamp(-1.0, 1.0), b.clamp(-1.0, 1.0))
}

/// (1 + a² + b²)^(−3/2): solid angle per unit face area (a, b) at distance 1.
pub(crate) fn jacobian_ab(a: f64, b: f64) -> f64 {
    let r2 = 1.0 + a * a + b * b;
    1.0 / (r2 * r2.sqrt())
}

/// Whole-image uv of a direction, inside its face's cell.
pub(crate) fn dir_to_uv(d: Vec3) -> Vec2 {
    let (face, a, b) = face_of(d);
    face.ab_to_uv(a, b)
}

/// [`dir_to_uv`] unrounded, in f64 (points kept inside their face's cell), so that tests can
/// bin a sample exactly as the texel lookup sees it.
#[cfg(test)]
pub(crate) fn dir_to_uv_f64(d: Vec3) -> (f64, f64) {
    let (face, a, b) = face_of(d);
    let (col, row) = face.cell();
    let inside = |t: f64| t.clamp(0.0, 1.0 - 1e-12);
    ((col as f64 + inside((a + 1.0) * 0.5)) / 4.0, (row as f64 + inside((1.0 - b) * 0.5)) / 3.0)
}

/// The face and (a, b) at whole-image uv; None outside the cross.
fn face_at_uv(uv: Vec2) -> Option<(Face, f64, f64)> {
    let fu = uv.x as f64 * 4.0;
    let fv = uv.y as f64 * 3.0;
    let (col, row) = (fu.floor(), fv.floor());
    let face = Face::at(col, row)?;
    let (a, b) = ab(fu - col, fv - row);
    Some((face, a, b))
}

/// The unit direction at whole-image uv; None outside the cross.
pub(crate) fn uv_to_dir(uv: Vec2) -> Option<Vec3> {
    face_at_uv(uv).map(|(face, a, b)| face.ab_to_dir(a, b))
}

/// |dω/d(u,v)| = 48 (1 + a² + b²)^(−3/2), since da/du = 8 and db/dv = 6; 0 outside the cross.
pub(crate) fn jacobian(uv: Vec2) -> f32 {
    face_at_uv(uv).map_or(0.0, |(_, a, b)| (48.0 * jacobian_ab(a, b)) as f32)
}

/// The texel a direction falls in, found on its own face: column = (a+1)/2·S,
/// row = (1−b)/2·S, clamped into that face.
pub(crate) fn texel(d: Vec3, width: usize, height: usize) -> (usize, usize) {
    let p = texel_point(d, width, height);
    (p.x, p.y)
}

/// [`texel`] with the point's place inside the texel.
pub(crate) fn texel_point(d: Vec3, width: usize, _height: usize) -> TexelPoint {
    let s = width / 4;
    let (face, a, b) = face_of(d);
    let (fc, fr) = face.cell();
    let p = TexelPoint::of((a + 1.0) * 0.5 * s as f64, (1.0 - b) * 0.5 * s as f64, s, s);
    TexelPoint { x: fc * s + p.x, y: fr * s + p.y, ..p }
}

/// A cross of faces of side S.
#[derive(Clone, Debug)]
pub(crate) struct Cube {
    side: usize,
    width: usize,
    height: usize,
}

impl Cube {
    /// The cross of a 4S×3S image.
    pub fn new(width: usize, height: usize) -> Self {
        Cube { side: width / 4, width, height }
    }

    /// The face of texel (x, y) and the (a, b) of its point at in-texel (sx, sy) ∈ [0,1]²; None
    /// outside the cross.
    #[inline]
    fn texel_ab(&self, x: usize, y: usize, sx: f64, sy: f64) -> Option<(Face, f64, f64)> {
        let s = self.side;
        let face = Face::at_cell(x / s, y / s)?;
        let sf = s as f64;
        let (a, b) = ab(((x % s) as f64 + sx) / sf, ((y % s) as f64 + sy) / sf);
        Some((face, a, b))
    }

    /// Texel (x, y)'s neighbour at offset (dx, dy): on its own face, or across a face edge the
    /// adjacent face's edge texel, found as the texel of the direction through the neighbour's
    /// centre on the face's plane extended (that direction's coordinate along the edge, b·S/(S+1)
    /// for row j's b, stays in row j: the row of the neighbour is (j+1)·S/(S+1) ∈ (j, j+1)).
    /// At a cube corner the diagonal neighbour is none: three faces meet there, not four.
    pub fn neighbour(&self, x: usize, y: usize, dx: i32, dy: i32) -> Option<(usize, usize)> {
        let s = self.side as i64;
        let face = Face::at_cell(x / self.side, y / self.side)?;
        let (i, j) = ((x % self.side) as i64 + dx as i64, (y % self.side) as i64 + dy as i64);
        let inside = |t: i64| (0..s).contains(&t);
        match (inside(i), inside(j)) {
            (true, true) => Some(((x as i64 + dx as i64) as usize, (y as i64 + dy as i64) as usize)),
            (false, false) => None,
            _ => {
                let (a, b) = ab((i as f64 + 0.5) / s as f64, (j as f64 + 0.5) / s as f64);
                Some(texel(face.ab_to_dir(a, b), self.width, self.height))
            }
        }
    }

    /// The exact solid angle of texel (x, y); 0 outside the cross.
    pub fn texel_solid_angle(&self, x: usize, y: usize) -> f64 {
        let (Some((_, a0, b1)), Some((_, a1, b0))) = (self.texel_ab(x, y, 0.0, 0.0), self.texel_ab(x, y, 1.0, 1.0))
        else {
            return 0.0;
        };
        // Solid angle of [0,a]×[0,b] on the plane at distance 1 is atan(ab/√(1+a²+b²)).
        let f = |a: f64, b: f64| (a * b / (1.0 + a * a + b * b).sqrt()).atan();
        (f(a1, b1) - f(a0, b1) - f(a1, b0) + f(a0, b0)).max(0.0)
    }

    /// The direction at in-texel coordinates `s` ∈ [0,1]² of texel (x, y), uniform in the image;
    /// None outside the cross.
    #[inline]
    pub fn point_in_texel(&self, x: usize, y: usize, s: Vec2) -> Option<Vec3> {
        let (face, a, b) = self.texel_ab(x, y, s.x as f64, s.y as f64)?;
        Some(face.ab_to_dir(a, b))
    }

    /// The solid-angle pdf at map-frame direction `d` of a texel chosen with probability `p`
    /// and sampled uniformly in uv: p·W·H / |dω/d(u,v)|.
    pub fn pdf(&self, p: f64, d: Vec3) -> f64 {
        let (_, a, b) = face_of(d);
        let (w, h) = (self.width as f64, self.height as f64);
        p * w * h / (48.0 * jacobian_ab(a, b))
    }
}
