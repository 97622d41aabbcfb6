//! How an environment image wraps the sphere of directions (SPEC section 3): the [`Mapping`]
//! names the three, each in its own file (`latlong.rs`, `angular.rs`, `cube.rs`) with its
//! direction ↔ uv, Jacobian, texel lookup, texel solid angle, point inside a texel and pdf;
//! this file dispatches to them, and they answer look-ups in the terms of [`super::texel`].
//!
//! One internal convention for all three mappings: `uv` covers the **whole image**, u to the right
//! and v **down** (v = row / H), both in [0,1). SPEC writes the angular map with its v pointing up;
//! here that v is `1 − v`, so every mapping's texel is simply (floor(u·W), floor(v·H)) except the
//! cube, whose texel is found from its face so that a face edge never spills into a neighbour.

use glam::{Vec2, Vec3};

use super::angular::{self, Angular};
use super::cube::{self, Cube};
use super::latlong::{self, LatLong};
use super::texel::TexelPoint;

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
            Mapping::LatLong => latlong::dir_to_uv(d),
            Mapping::Angular => angular::dir_to_uv(d),
            Mapping::Cube => cube::dir_to_uv(d),
        }
    }

    /// [`Mapping::dir_to_uv`] unrounded, in f64 (cube points kept inside their face's cell), so
    /// that tests can bin a sample exactly as the texel lookup sees it.
    #[cfg(test)]
    pub(crate) fn dir_to_uv_f64(self, d: Vec3) -> (f64, f64) {
        match self {
            Mapping::LatLong => latlong::uv64(d),
            Mapping::Angular => angular::uv64(d),
            Mapping::Cube => cube::dir_to_uv_f64(d),
        }
    }

    /// Unit direction (map frame) at whole-image `uv`; `None` outside the angular disk or the cube cross.
    pub fn uv_to_dir(self, uv: Vec2) -> Option<Vec3> {
        if !(uv.x.is_finite() && uv.y.is_finite()) {
            return None;
        }
        match self {
            Mapping::LatLong => Some(latlong::uv_to_dir(uv)),
            Mapping::Angular => angular::uv_to_dir(uv),
            Mapping::Cube => cube::uv_to_dir(uv),
        }
    }

    /// |dω/d(u,v)| for whole-image uv (0 outside the valid region).
    ///
    /// latlong 2π² sin(πv); angular 4π sin(πρ)/ρ with ρ = 2|uv − ½| (4π² at the centre);
    /// cube 48 (1 + a² + b²)^(−3/2), since da/du = 8 and db/dv = 6 on top of SPEC's per-(a,b) form.
    pub fn jacobian(self, uv: Vec2) -> f32 {
        match self {
            Mapping::LatLong => latlong::jacobian(uv),
            Mapping::Angular => angular::jacobian(uv),
            Mapping::Cube => cube::jacobian(uv),
        }
    }

    /// The texel (column, row) that nearest-texel lookup reads for a unit map-frame direction.
    ///
    /// latlong and angular: (floor(u·W), floor(v·H)) clamped; cube: found on the direction's own
    /// face, column = (a+1)/2·S, row = (1−b)/2·S clamped into that face.
    #[inline]
    pub fn texel(self, d: Vec3, width: usize, height: usize) -> (usize, usize) {
        match self {
            Mapping::LatLong => latlong::texel(d, width, height),
            Mapping::Angular => angular::texel(d, width, height),
            Mapping::Cube => cube::texel(d, width, height),
        }
    }

    /// [`Mapping::texel`] with the direction's place inside the texel (the same texel).
    #[inline]
    pub(crate) fn texel_point(self, d: Vec3, width: usize, height: usize) -> TexelPoint {
        match self {
            Mapping::LatLong => latlong::texel_point(d, width, height),
            Mapping::Angular => angular::texel_point(d, width, height),
            Mapping::Cube => cube::texel_point(d, width, height),
        }
    }
}

/// A mapping at one image size: what an [`super::Environment`] asks of its texels.
#[derive(Clone, Debug)]
pub(crate) enum Layout {
    LatLong(LatLong),
    Angular(Angular),
    Cube(Cube),
}

impl Layout {
    /// `mapping` over a W×H image (of the shape the mapping needs).
    pub fn new(mapping: Mapping, width: usize, height: usize) -> Self {
        match mapping {
            Mapping::LatLong => Layout::LatLong(LatLong::new(width, height)),
            Mapping::Angular => Layout::Angular(Angular::new(width, height)),
            Mapping::Cube => Layout::Cube(Cube::new(width, height)),
        }
    }

    /// The solid angle of texel (x, y)'s valid part: exact for latlong and cube, by quadrature
    /// for angular; 0 outside the disk or the cross.
    pub fn texel_solid_angle(&self, x: usize, y: usize) -> f64 {
        match self {
            Layout::LatLong(l) => l.texel_solid_angle(y),
            Layout::Angular(a) => a.texel_solid_angle(x, y),
            Layout::Cube(c) => c.texel_solid_angle(x, y),
        }
    }

    /// The map-frame direction at in-texel coordinates `s` ∈ [0,1]² of texel (x, y), placed with
    /// the mapping's within-texel density; None outside the valid region.
    #[inline]
    pub fn point_in_texel(&self, x: usize, y: usize, s: Vec2) -> Option<Vec3> {
        match self {
            Layout::LatLong(l) => Some(l.point_in_texel(x, y, s)),
            Layout::Angular(a) => a.point_in_texel(x, y, s),
            Layout::Cube(c) => c.point_in_texel(x, y, s),
        }
    }

    /// The solid-angle pdf at map-frame direction `d`, which lies in texel (x, y), of a texel
    /// chosen with probability `p` > 0.
    #[inline]
    pub fn pdf(&self, p: f64, d: Vec3, x: usize, y: usize) -> f64 {
        match self {
            Layout::LatLong(l) => l.pdf(p, y),
            Layout::Angular(a) => a.pdf(p, d, x, y),
            Layout::Cube(c) => c.pdf(p, d),
        }
    }

    /// The texel (column, row) that texel (x, y)'s neighbour at offset (dx, dy) ∈ {−1, 0, 1}²
    /// is for bilinear look-ups, or `None` where there is none: latlong columns wrap across the
    /// seam and rows clamp at the poles; angular neighbours outside the disk (or the image) are
    /// none; cube neighbours across a face edge are the adjacent face's edge texels, and the
    /// diagonal neighbour at a cube corner (where three faces meet) is none.
    #[inline]
    pub fn neighbour(&self, x: usize, y: usize, dx: i32, dy: i32) -> Option<(usize, usize)> {
        match self {
            Layout::LatLong(l) => Some(l.neighbour(x, y, dx, dy)),
            Layout::Angular(a) => a.neighbour(x, y, dx, dy),
            Layout::Cube(c) => c.neighbour(x, y, dx, dy),
        }
    }

    /// Bytes of the mapping's own tables.
    pub fn memory_bytes(&self) -> usize {
        match self {
            Layout::LatLong(l) => l.memory_bytes(),
            _ => 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::cube::Face;
    use std::f64::consts::PI;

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
