//! How an environment image wraps the sphere of directions (SPEC section 3).
//!
//! One internal convention for all three mappings: `uv` covers the **whole image**, u to the right
//! and v **down** (v = row / H), both in [0,1). SPEC writes the angular map with its v pointing up;
//! here that v is `1 − v`, so every mapping's texel is simply (floor(u·W), floor(v·H)) except the
//! cube, whose texel is found from its face so that a face edge never spills into a neighbour.

use glam::{Vec2, Vec3};
use std::f64::consts::PI;

use crate::sampling::ONE_MINUS_EPSILON;

/// An environment-map parameterisation of the sphere of directions (`--env-mapping`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, clap::ValueEnum)]
pub enum Mapping {
    /// Equirectangular: u = atan2(x, −z)/2π wrapped into [0,1), v = acos(y)/π.
    #[default]
    #[value(name = "latlong")]
    LatLong,
    /// Debevec light probe: centre +Z, rim of the inscribed disk −Z, radius ∝ polar angle.
    Angular,
    /// Horizontal cross of six faces, 4×3 faces of side S (−X, −Z, +X, +Z in the middle row).
    Cube,
}

crate::choice::named_choice!(Mapping, "environment mapping");

impl Mapping {
    /// Whole-image uv ∈ [0,1)² of a direction in the map frame (any length; exactly −Z, which is
    /// the whole angular rim, goes to the rim point (0, ½) rather than SPEC's r = 0 centre).
    pub fn dir_to_uv(self, d: Vec3) -> Vec2 {
        match self {
            Mapping::LatLong => latlong_dir_to_uv(d),
            Mapping::Angular => angular_dir_to_uv(d),
            Mapping::Cube => {
                let (face, a, b) = cube_face(d);
                face.ab_to_uv(a, b)
            }
        }
    }

    /// [`Mapping::dir_to_uv`] unrounded, in f64 (cube points kept inside their face's cell), so
    /// that tests can bin a sample exactly as the texel lookup sees it.
    #[cfg(test)]
    pub(crate) fn dir_to_uv_f64(self, d: Vec3) -> (f64, f64) {
        match self {
            Mapping::LatLong => latlong_uv64(d),
            Mapping::Angular => angular_uv64(d),
            Mapping::Cube => {
                let (face, a, b) = cube_face(d);
                let (col, row) = face.cell();
                let inside = |t: f64| t.clamp(0.0, 1.0 - 1e-12);
                ((col as f64 + inside((a + 1.0) * 0.5)) / 4.0, (row as f64 + inside((1.0 - b) * 0.5)) / 3.0)
            }
        }
    }

    /// Unit direction (map frame) at whole-image `uv`; `None` outside the angular disk or the cube cross.
    pub fn uv_to_dir(self, uv: Vec2) -> Option<Vec3> {
        if !(uv.x.is_finite() && uv.y.is_finite()) {
            return None;
        }
        match self {
            Mapping::LatLong => {
                let (sp, cp) = (2.0 * PI * uv.x as f64).sin_cos();
                let (st, ct) = (PI * uv.y as f64).sin_cos();
                Some(Vec3::new((sp * st) as f32, ct as f32, (-cp * st) as f32))
            }
            Mapping::Angular => {
                let qx = uv.x as f64 - 0.5;
                // SPEC's angular v points up: v_spec = 1 − v, so the probe's +y is −(v − 0.5).
                let qy = 0.5 - uv.y as f64;
                let q = qx.hypot(qy);
                let rho = 2.0 * q;
                if rho > 1.0 {
                    return None;
                }
                if q == 0.0 {
                    return Some(Vec3::Z);
                }
                let (st, ct) = (PI * rho).sin_cos();
                Some(Vec3::new((st * qx / q) as f32, (st * qy / q) as f32, ct as f32))
            }
            Mapping::Cube => {
                let fu = uv.x as f64 * 4.0;
                let fv = uv.y as f64 * 3.0;
                let (col, row) = (fu.floor(), fv.floor());
                let face = Face::at(col, row)?;
                let a = 2.0 * (fu - col) - 1.0;
                let b = 1.0 - 2.0 * (fv - row);
                Some(face.ab_to_dir(a, b))
            }
        }
    }

    /// |dω/d(u,v)| for whole-image uv (0 outside the valid region).
    ///
    /// latlong 2π² sin(πv); angular 4π sin(πρ)/ρ with ρ = 2|uv − ½| (4π² at the centre);
    /// cube 48 (1 + a² + b²)^(−3/2), since da/du = 8 and db/dv = 6 on top of SPEC's per-(a,b) form.
    pub fn jacobian(self, uv: Vec2) -> f32 {
        match self {
            Mapping::LatLong => {
                if !(0.0..=1.0).contains(&uv.y) {
                    return 0.0;
                }
                (2.0 * PI * PI * (PI * uv.y as f64).sin()) as f32
            }
            Mapping::Angular => {
                let rho = 2.0 * (uv.x as f64 - 0.5).hypot(uv.y as f64 - 0.5);
                angular_jacobian_rho(rho) as f32
            }
            Mapping::Cube => {
                let fu = uv.x as f64 * 4.0;
                let fv = uv.y as f64 * 3.0;
                let (col, row) = (fu.floor(), fv.floor());
                if Face::at(col, row).is_none() {
                    return 0.0;
                }
                let a = 2.0 * (fu - col) - 1.0;
                let b = 1.0 - 2.0 * (fv - row);
                (48.0 * cube_jacobian_ab(a, b)) as f32
            }
        }
    }

    /// The texel (column, row) that nearest-texel lookup reads for a unit map-frame direction.
    ///
    /// latlong and angular: (floor(u·W), floor(v·H)) clamped; cube: found on the direction's own
    /// face, column = (a+1)/2·S, row = (1−b)/2·S clamped into that face.
    pub fn texel(self, d: Vec3, width: usize, height: usize) -> (usize, usize) {
        match self {
            Mapping::LatLong | Mapping::Angular => {
                let (u, v) = if self == Mapping::LatLong { latlong_uv64(d) } else { angular_uv64(d) };
                (floor_clamp(u * width as f64, width), floor_clamp(v * height as f64, height))
            }
            Mapping::Cube => {
                let s = width / 4;
                let (face, a, b) = cube_face(d);
                let (fc, fr) = face.cell();
                let cx = floor_clamp((a + 1.0) * 0.5 * s as f64, s);
                let cy = floor_clamp((1.0 - b) * 0.5 * s as f64, s);
                (fc * s + cx, fr * s + cy)
            }
        }
    }
}

/// floor(x) as an index clamped to [0, n−1] (n ≥ 1); NaN goes to 0.
fn floor_clamp(x: f64, n: usize) -> usize {
    if x.is_nan() || x <= 0.0 {
        0
    } else {
        (x.floor() as usize).min(n.saturating_sub(1))
    }
}

/// Clamp a coordinate into [0, 1) so that it floors into a texel of the image, not past the last.
fn clamp01(x: f64) -> f32 {
    (x as f32).clamp(0.0, ONE_MINUS_EPSILON)
}

fn latlong_dir_to_uv(d: Vec3) -> Vec2 {
    let (u, v) = latlong_uv64(d);
    // u can round to exactly 1 just below the seam; wrap it to the seam's other side.
    let mut uf = u as f32;
    if uf >= 1.0 {
        uf = 0.0;
    }
    Vec2::new(uf.max(0.0), clamp01(v))
}

/// Lat-long (u, v) in f64, u ∈ [0,1), v ∈ [0,1]: texel lookups use these unrounded values so that
/// a point just inside a texel edge is not pushed across it by rounding to f32.
fn latlong_uv64(d: Vec3) -> (f64, f64) {
    let (x, y, z) = (d.x as f64, d.y as f64, d.z as f64);
    let mut u = x.atan2(-z) / (2.0 * PI);
    if u < 0.0 {
        u += 1.0;
    }
    if u >= 1.0 {
        u = 0.0;
    }
    // atan2 of (sin θ, cos θ) equals SPEC's acos(y) for a unit d, but stays precise at the poles
    // where acos of an f32 near ±1 loses most of its digits.
    let v = x.hypot(z).atan2(y) / PI;
    (u, v)
}

fn angular_dir_to_uv(d: Vec3) -> Vec2 {
    let (u, v) = angular_uv64(d);
    Vec2::new(clamp01(u), clamp01(v))
}

/// Angular (u, v) in f64 (v down), on the closed disk; see [`latlong_uv64`] for why f64.
fn angular_uv64(d: Vec3) -> (f64, f64) {
    let (x, y, z) = (d.x as f64, d.y as f64, d.z as f64);
    let s = x.hypot(y);
    // atan2(s, z) is SPEC's acos(z) for a unit d, precise near ±Z where acos is ill-conditioned.
    let theta = s.atan2(z);
    let (ux, uy) = if s > 0.0 {
        // u = ½ + x·acos(z)/(2π s): the radius ½·θ/π along the unit vector (x, y)/s.
        let r = 0.5 * (theta / PI) / s;
        (x * r, y * r)
    } else if z < 0.0 {
        // Exactly −Z is the whole rim; SPEC's r = 0 (meant for +Z) would put it at the centre,
        // which is +Z's texel. Pick the rim point that −X-ward neighbours converge to.
        (-0.5, 0.0)
    } else {
        (0.0, 0.0)
    };
    (0.5 + ux, 0.5 - uy)
}

/// 4π sin(πρ)/ρ for ρ ∈ [0,1] (limit 4π² at ρ = 0), 0 outside; sin(π(1−ρ)) keeps the rim precise.
pub(crate) fn angular_jacobian_rho(rho: f64) -> f64 {
    if !(0.0..=1.0).contains(&rho) {
        return 0.0;
    }
    if rho < 1e-4 {
        // sin(πρ)/ρ = π(1 − (πρ)²/6 + …); the series avoids 0/0 at the centre.
        let x = PI * rho;
        return 4.0 * PI * PI * (1.0 - x * x / 6.0);
    }
    4.0 * PI * (PI * (1.0 - rho)).sin() / rho
}

/// (1 + a² + b²)^(−3/2): solid angle per unit face area (a, b) at distance 1.
pub(crate) fn cube_jacobian_ab(a: f64, b: f64) -> f64 {
    let r2 = 1.0 + a * a + b * b;
    1.0 / (r2 * r2.sqrt())
}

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

/// The face a direction hits (largest |component|; ties go X, then Y, then Z) and its (a, b).
pub(crate) fn cube_face(d: Vec3) -> (Face, f64, f64) {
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

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Vec3, b: Vec3, tol: f32) -> bool {
        (a - b).length() <= tol
    }

    /// Deterministic well-spread unit directions (a Fibonacci sphere) plus the special ones.
    fn directions(n: usize) -> Vec<Vec3> {
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        let mut v: Vec<Vec3> = (0..n)
            .map(|i| {
                let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
                let r = (1.0 - z * z).sqrt();
                let p = golden * i as f64;
                Vec3::new((r * p.cos()) as f32, z as f32, (r * p.sin()) as f32)
            })
            .collect();
        let e = 1e-3f32;
        for d in [
            Vec3::X,
            -Vec3::X,
            Vec3::Y,
            -Vec3::Y,
            Vec3::Z,
            Vec3::new(0.0, 0.0, -1.0),
            Vec3::new(e, 1.0, 0.0),
            Vec3::new(e, -1.0, -e),
            Vec3::new(e, 0.3, -1.0),
            Vec3::new(-e, 0.3, -1.0),
            Vec3::new(e, e, -1.0),
            Vec3::new(-e, -e, -1.0),
            Vec3::new(e, 0.0, 1.0),
            Vec3::new(1.0, 1.0, 1.0),
            Vec3::new(-1.0, 1.0, -1.0),
            Vec3::new(1.0, -1.0, 1.0),
            Vec3::new(-1.0, -1.0, -1.0),
            Vec3::new(1.0, 1.0, 0.3),
            Vec3::new(1.0, 0.2, 1.0),
            Vec3::new(0.2, -1.0, -1.0),
            Vec3::new(-1.0, 0.5, 1.0),
        ] {
            v.push(d.normalize());
        }
        v
    }

    #[test]
    fn round_trip_dir_uv_dir() {
        for m in [Mapping::LatLong, Mapping::Angular, Mapping::Cube] {
            for d in directions(4000) {
                let uv = m.dir_to_uv(d);
                assert!((0.0..1.0).contains(&uv.x) && (0.0..1.0).contains(&uv.y), "{m} {d} {uv}");
                let back = m.uv_to_dir(uv).unwrap_or_else(|| panic!("{m} {d} -> {uv} invalid"));
                // The lat-long poles and the probe rim are singular: there the uv → dir step is
                // stretched, so compare with a tolerance that follows the stretching.
                let tol = match m {
                    Mapping::Angular if d.z < -0.999 => 2e-3,
                    _ => 2e-5,
                };
                if m == Mapping::Angular && d.z == -1.0 {
                    assert!(close(back, d, 1e-3), "{m}: −Z -> {uv} -> {back}");
                    continue;
                }
                assert!(close(back, d, tol), "{m}: {d} -> {uv} -> {back}");
            }
        }
    }

    #[test]
    fn round_trip_uv_dir_uv() {
        for m in [Mapping::LatLong, Mapping::Angular, Mapping::Cube] {
            let n = 97;
            for i in 0..n {
                for j in 0..n {
                    let uv = Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
                    let Some(d) = m.uv_to_dir(uv) else {
                        continue;
                    };
                    assert!((d.length() - 1.0).abs() < 1e-5);
                    let back = m.dir_to_uv(d);
                    // Angular near the rim: uv changes fast with d, so allow a bit more there.
                    let tol = if m == Mapping::Angular && (uv - 0.5).length() > 0.49 { 1e-3 } else { 2e-5 };
                    assert!((back - uv).length() < tol, "{m}: {uv} -> {d} -> {back}");
                }
            }
        }
    }

    #[test]
    fn spec_formulas() {
        let ll = Mapping::LatLong;
        assert_eq!(ll.dir_to_uv(Vec3::Y).y, 0.0);
        assert!(ll.dir_to_uv(-Vec3::Y).y > 0.99999);
        assert_eq!(ll.dir_to_uv(-Vec3::Z), Vec2::new(0.0, 0.5));
        assert!((ll.dir_to_uv(Vec3::X) - Vec2::new(0.25, 0.5)).length() < 1e-6);
        assert!((ll.dir_to_uv(Vec3::Z) - Vec2::new(0.5, 0.5)).length() < 1e-6);
        assert!((ll.dir_to_uv(-Vec3::X) - Vec2::new(0.75, 0.5)).length() < 1e-6);

        let an = Mapping::Angular;
        assert_eq!(an.dir_to_uv(Vec3::Z), Vec2::new(0.5, 0.5));
        assert!(close(an.uv_to_dir(Vec2::splat(0.5)).unwrap_or_default(), Vec3::Z, 1e-7));
        // +X is halfway out to the right, +Y halfway up (SPEC's v up is our v down).
        assert!((an.dir_to_uv(Vec3::X) - Vec2::new(0.75, 0.5)).length() < 1e-6);
        assert!((an.dir_to_uv(Vec3::Y) - Vec2::new(0.5, 0.25)).length() < 1e-6);
        assert!(an.uv_to_dir(Vec2::new(0.02, 0.02)).is_none());

        let cu = Mapping::Cube;
        // −Z centre is the centre of the second face of the middle row.
        assert!((cu.dir_to_uv(-Vec3::Z) - Vec2::new(1.5 / 4.0, 1.5 / 3.0)).length() < 1e-6);
        assert!((cu.dir_to_uv(Vec3::X) - Vec2::new(2.5 / 4.0, 1.5 / 3.0)).length() < 1e-6);
        assert!((cu.dir_to_uv(Vec3::Z) - Vec2::new(3.5 / 4.0, 1.5 / 3.0)).length() < 1e-6);
        assert!((cu.dir_to_uv(-Vec3::X) - Vec2::new(0.5 / 4.0, 1.5 / 3.0)).length() < 1e-6);
        assert!((cu.dir_to_uv(Vec3::Y) - Vec2::new(1.5 / 4.0, 0.5 / 3.0)).length() < 1e-6);
        assert!((cu.dir_to_uv(-Vec3::Y) - Vec2::new(1.5 / 4.0, 2.5 / 3.0)).length() < 1e-6);
        // −Z face: a = x/|z| to the right, b = y/|z| up.
        let d = Vec3::new(0.5, 0.25, -1.0).normalize();
        let uv = cu.dir_to_uv(d);
        let expect = Vec2::new((1.0 + 0.75) / 4.0, (1.0 + 0.375) / 3.0);
        assert!((uv - expect).length() < 1e-6, "{uv} vs {expect}");
        assert!(cu.uv_to_dir(Vec2::new(0.1, 0.1)).is_none());
        assert!(cu.uv_to_dir(Vec2::new(0.9, 0.9)).is_none());
        // Texels: −Z centre in a 8×6 cross (S = 2) is column 2 or 3, row 2 or 3 of the −Z face.
        let (c, r) = cu.texel(Vec3::new(0.1, 0.1, -1.0).normalize(), 8, 6);
        assert_eq!((c, r), (3, 2));
        let (c, r) = ll.texel(Vec3::Y, 8, 4);
        assert_eq!(r, 0);
        assert!(c < 8);
    }

    #[test]
    fn cube_edges_stay_on_their_face() {
        // Directions exactly on an edge between a face and an empty cell of the cross.
        for d in [
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(-1.0, 1.0, 0.0),
            Vec3::new(0.0, 1.0, 1.0),
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(1.0, 1.0, 1.0),
            Vec3::new(1.0, -1.0, 1.0),
        ] {
            let d = d.normalize();
            let uv = Mapping::Cube.dir_to_uv(d);
            let back = Mapping::Cube.uv_to_dir(uv);
            assert!(back.is_some_and(|b| close(b, d, 1e-5)), "{d} -> {uv} -> {back:?}");
            let (c, r) = Mapping::Cube.texel(d, 400, 300);
            assert!(Face::at_cell(c / 100, r / 100).is_some(), "{d} -> texel {c},{r}");
        }
    }

    /// Integral of J over the unit square by a midpoint rule (n×n), summing only valid points.
    fn integral(m: Mapping, n: usize) -> f64 {
        let mut s = 0.0;
        for i in 0..n {
            for j in 0..n {
                let uv = Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
                s += m.jacobian(uv) as f64;
            }
        }
        s / (n * n) as f64
    }

    #[test]
    fn jacobians_integrate_to_4pi() {
        let four_pi = 4.0 * PI;
        for (m, tol) in [
            (Mapping::LatLong, 1e-5),
            // The disk's edge cuts the midpoint grid; J → 0 there so the error stays small.
            (Mapping::Angular, 1e-3),
            (Mapping::Cube, 1e-5),
        ] {
            let got = integral(m, 1200);
            assert!(((got - four_pi) / four_pi).abs() < tol, "{m}: ∫J = {got}");
        }
    }

    #[test]
    fn jacobians_match_finite_differences() {
        let mut rng = crate::sampling::xorshift::XorShift64::new(0x2545_f491_4f6c_dd1d);
        let mut rnd = || rng.next_f64();
        for m in [Mapping::LatLong, Mapping::Angular, Mapping::Cube] {
            let mut checked = 0;
            while checked < 300 {
                let (u, v) = (rnd(), rnd());
                let h = 1e-4;
                let at = |du: f64, dv: f64| m.uv_to_dir(Vec2::new((u + du) as f32, (v + dv) as f32));
                let (Some(c), Some(pu), Some(mu), Some(pv), Some(mv)) =
                    (at(0.0, 0.0), at(h, 0.0), at(-h, 0.0), at(0.0, h), at(0.0, -h))
                else {
                    continue;
                };
                // Stay away from the cube's face seams and the angular rim, where the difference
                // straddles a kink or leaves the region.
                if m == Mapping::Cube {
                    let fu = u * 4.0 - (u * 4.0).floor();
                    let fv = v * 3.0 - (v * 3.0).floor();
                    if fu.min(1.0 - fu) < 0.01 || fv.min(1.0 - fv) < 0.01 {
                        continue;
                    }
                }
                if m == Mapping::Angular && (u - 0.5).hypot(v - 0.5) > 0.49 {
                    continue;
                }
                let _ = c;
                let du = (pu - mu) / (2.0 * h as f32);
                let dv = (pv - mv) / (2.0 * h as f32);
                let fd = du.cross(dv).length();
                let j = m.jacobian(Vec2::new(u as f32, v as f32));
                assert!((fd - j).abs() <= 2e-3 * j.max(1.0), "{m} at ({u},{v}): fd {fd} vs J {j}");
                checked += 1;
            }
        }
    }

    #[test]
    fn parse_names() {
        assert_eq!("latlong".parse::<Mapping>().ok(), Some(Mapping::LatLong));
        assert_eq!("Angular".parse::<Mapping>().ok(), Some(Mapping::Angular));
        assert_eq!("cube".parse::<Mapping>().ok(), Some(Mapping::Cube));
        let e = "sphere".parse::<Mapping>().err().map(|e| e.to_string()).unwrap_or_default();
        assert!(e.contains("latlong") && e.contains("angular") && e.contains("cube"), "{e}");
    }
}
