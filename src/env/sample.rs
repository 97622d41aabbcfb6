//! Light samples drawn from an [`Environment`]'s importance-sampling distributions, one at a
//! time and in batches ([`Draws`]): a texel from the distribution, then a point inside it, with
//! its radiance and pdf from the same look-up as any other direction's.

use glam::{Vec2, Vec3};

use super::latlong;
use super::mapping::Layout;
use super::{filter, own_lum, Environment, Filter, Importance};
use crate::sampling::CellDraw;
use crate::Rgb;

/// A direction drawn from an environment's importance-sampling distribution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnvSample {
    /// Unit direction in world space (towards the environment).
    pub dir: Vec3,
    /// Radiance arriving from `dir` (= `Environment::radiance(dir)`, scale applied).
    pub radiance: Rgb,
    /// Density of `dir` per unit solid angle (= `Environment::pdf(dir)` > 0).
    pub pdf: f32,
}

/// Scratch space of [`Environment::sample_many`]: the texels drawn, and where the samples'
/// directions fall for their look-ups.
#[derive(Default)]
pub struct Draws {
    cells: Vec<CellDraw>,
    /// The lat-long angles (φ, cos θ) of each sample's point in its texel.
    phi: Vec<f32>,
    cos_theta: Vec<f32>,
    dirs: Vec<Vec3>,
    points: latlong::Points,
}

impl Draws {
    /// Bytes per sample drawn.
    pub const BYTES_PER_ITEM: usize = std::mem::size_of::<CellDraw>()
        + 2 * std::mem::size_of::<f32>()
        + std::mem::size_of::<Vec3>()
        + latlong::Points::BYTES_PER_ITEM;
}

impl Environment {
    /// Draws a direction with density [`Environment::pdf`] from two uniforms in [0,1)²;
    /// `None` if the map has no distribution or the sample has weight zero (measure-zero edges).
    pub fn sample(&self, u: Vec2) -> Option<EnvSample> {
        self.sample_from(Importance::Luminance, u)
    }

    /// Draws a direction from the distribution of `importance`, with density
    /// [`Environment::pdf_of`]; `None` as for [`Environment::sample`].
    pub fn sample_from(&self, importance: Importance, u: Vec2) -> Option<EnvSample> {
        let dist = self.distribution(importance)?;
        let ((x, y), _, s) = dist.sample_discrete(u);
        self.sample_in_texel(importance, x, y, s)
    }

    /// [`Environment::sample_from`] of every `u` (`out[i]` for `u[i]`), the same samples drawn
    /// stage by stage over all of them (rows, then columns, then points in the texels, then
    /// their radiances), so that the table look-ups of many samples are in flight together;
    /// `draws` is scratch space. With `normals` (one per sample), a sample whose direction d has
    /// d·n ≤ 0, below the surface it was drawn for, comes out as None without its radiance and
    /// pdf look-up: under a map's own distribution about half the samples of a surface point.
    pub fn sample_many(
        &self,
        importance: Importance,
        u: &[Vec2],
        normals: Option<&[Vec3]>,
        draws: &mut Draws,
        out: &mut Vec<Option<EnvSample>>,
    ) {
        out.clear();
        let Draws { cells, phi, cos_theta, dirs, points } = draws;
        let Some(dist) = self.distribution(importance) else {
            out.resize(u.len(), None);
            return;
        };
        // `<=` rather than `>`, so that a NaN normal culls nothing (the caller's test decides).
        let below = |i: usize, d: Vec3| normals.is_some_and(|n| d.dot(n[i]) <= 0.0);
        dist.sample_discrete_many(u, cells);
        let Layout::LatLong(rows) = &self.layout else {
            out.extend(cells.iter().enumerate().map(|(i, c)| {
                self.sample_in_texel(importance, c.x as usize, c.y as usize, c.s).filter(|s| !below(i, s.dir))
            }));
            return;
        };
        // Lat-long points well inside their texel (the fast path of `sample_in_texel`): their
        // angles, then (over arrays) their directions, then under `nearest` the pdf from the
        // probability the draw found (bit for bit the texel's stored pdf, without reading it);
        // their radiances (and under `bilinear`, pdfs) are gathered in a pass of their own.
        // Other points (φ = NaN here) take `sample_placed`'s careful path; done, x = MAX.
        // A texel wholly below its sample's normal is culled before its placement (x = MAX).
        phi.clear();
        cos_theta.clear();
        for (i, c) in cells.iter_mut().enumerate() {
            let (x, y) = (c.x as usize, c.y as usize);
            if normals.is_some_and(|n| rows.texel_below(x, y, self.to_map * n[i])) {
                c.x = u32::MAX;
                phi.push(0.0);
                cos_theta.push(1.0);
                continue;
            }
            let s = self.place_in_texel(rows, x, y, c.s);
            let (a, ct) = if Self::well_inside(rows, y, s) {
                rows.angles_in_texel_f32(x, y, s)
            } else {
                c.s = s;
                (f32::NAN, 1.0)
            };
            phi.push(a);
            cos_theta.push(ct);
        }
        latlong::directions_f32(phi, cos_theta, self.to_world, dirs);
        let mut pending = false;
        for (i, ((c, &dir), a)) in cells.iter_mut().zip(dirs.iter()).zip(phi.iter()).enumerate() {
            let (x, y) = (c.x as usize, c.y as usize);
            if c.x == u32::MAX {
                out.push(None);
                continue;
            }
            if a.is_nan() {
                out.push(self.sample_placed(importance, x, y, c.s).filter(|s| !below(i, s.dir)));
                c.x = u32::MAX;
                continue;
            }
            if below(i, dir) {
                out.push(None);
                c.x = u32::MAX;
                continue;
            }
            let pdf = rows.pdf(c.p, y) as f32;
            out.push((pdf > 0.0 && pdf.is_finite()).then_some(EnvSample { dir, radiance: Rgb::ZERO, pdf }));
            pending = true;
        }
        if !pending {
            return;
        }
        if self.filter == Filter::Nearest {
            for (c, o) in cells.iter().zip(out.iter_mut()) {
                if let (Some(s), true) = (o.as_mut(), c.x != u32::MAX) {
                    s.radiance = self.texels[c.y as usize * self.width + c.x as usize].radiance;
                }
            }
            return;
        }
        // Bilinear: the look-up `radiance_pdf_of(dir)` makes, so that the two agree bit for bit.
        // Where each pending direction falls first (arithmetic over arrays), then the texels.
        dirs.clear();
        dirs.extend(
            cells.iter().zip(out.iter()).filter_map(|(c, o)| o.as_ref().filter(|_| c.x != u32::MAX)).map(|s| s.dir),
        );
        latlong::texel_points(dirs, self.to_map, self.width, self.height, points);
        let (mut k, places) = (0, self.places_bilinear());
        for (c, o) in cells.iter().zip(out.iter_mut()) {
            if let (Some(s), true) = (o.as_mut(), c.x != u32::MAX) {
                let (p, cos_theta) = (points.get(k), points.cos_theta[k]);
                k += 1;
                if !places {
                    s.radiance = self.bilinear_latlong(rows, p);
                    continue;
                }
                let (radiance, q) = self.bilinear_latlong_q(rows, p, cos_theta);
                let pdf = Self::placed_pdf(self.texel_pdf(importance, p.y * self.width + p.x), q);
                if pdf > 0.0 && pdf.is_finite() {
                    (s.radiance, s.pdf) = (radiance, pdf);
                } else {
                    *o = None;
                }
            }
        }
    }

    /// The direction from uniforms `s` inside texel (x, y), chosen from the distribution of
    /// `importance`, with its radiance and pdf.
    #[inline]
    fn sample_in_texel(&self, importance: Importance, x: usize, y: usize, s: Vec2) -> Option<EnvSample> {
        match &self.layout {
            Layout::LatLong(rows) => self.sample_placed(importance, x, y, self.place_in_texel(rows, x, y, s)),
            _ => self.sample_placed(importance, x, y, s),
        }
    }

    /// The direction at in-texel coordinates `s` of texel (x, y) (already placed: see
    /// [`Environment::place_in_texel`]), chosen from the distribution of `importance`, with its
    /// radiance and pdf.
    #[inline]
    fn sample_placed(&self, importance: Importance, x: usize, y: usize, s: Vec2) -> Option<EnvSample> {
        // Fast path (lat-long): a point well inside its texel cannot round into a neighbour, so
        // the look-up below would only confirm (x, y); its pdf depends on the texel alone (but
        // in a placed texel, where it comes from the bilinear look-up of the direction). The
        // margin covers f32 rounding of the direction: the row's cos θ span must dwarf one ulp.
        if let Layout::LatLong(rows) = &self.layout {
            if Self::well_inside(rows, y, s) {
                // The texel first: its cache miss then overlaps with the direction's trigonometry.
                let i = y * self.width + x;
                let (radiance, pdf) = (self.texels[i].radiance, self.texel_pdf(importance, i));
                let dir = (self.to_world * rows.point_in_texel_f32(x, y, s)).normalize();
                let (radiance, pdf) = match self.filter {
                    Filter::Nearest => (radiance, pdf),
                    _ if self.places_bilinear() => {
                        self.bilinear_latlong_radiance_pdf(importance, rows, self.to_map * dir)
                    }
                    Filter::Bilinear => (self.radiance_in_map_frame(self.to_map * dir), pdf),
                };
                return (pdf > 0.0 && pdf.is_finite()).then_some(EnvSample { dir, radiance, pdf });
            }
        }
        // A point within ~1 ulp of a texel edge can land in the neighbouring texel once it is a
        // rounded f32 direction (and rotated). Then pull it towards the texel's centre by 2⁻²⁰,
        // then 2⁻¹⁰ of the texel: a deformation of measure ~10⁻⁷ that keeps the sample, its
        // radiance and its pdf on the texel that was chosen.
        let mut found = None;
        for shrink in [0.0, 1.0 / 1048576.0, 1.0 / 1024.0] {
            let s = Vec2::splat(0.5) + (s - Vec2::splat(0.5)) * (1.0 - shrink);
            let dir = (self.to_world * self.layout.point_in_texel(x, y, s)?).normalize();
            let d_map = self.to_map * dir;
            let texel = self.mapping.texel(d_map, self.width, self.height);
            found = Some((dir, d_map, texel));
            if texel == (x, y) {
                break;
            }
        }
        let (dir, d_map, (tx, ty)) = found?;
        // The pdf and radiance come from the same lookup as for any other direction, so that
        // pdf(sample.dir) == sample.pdf holds bit for bit.
        let (radiance, pdf) = match &self.layout {
            Layout::LatLong(rows) if self.places_bilinear() => {
                self.bilinear_latlong_radiance_pdf(importance, rows, d_map)
            }
            _ => (self.radiance_in_map_frame(d_map), self.pdf_in_map_frame(importance, d_map, tx, ty)),
        };
        if !(pdf > 0.0 && pdf.is_finite()) {
            return None;
        }
        Some(EnvSample { dir, radiance, pdf })
    }

    /// The in-texel point of uniforms `s` in texel (x, y): placed by the bilinear luminance when
    /// the map [`Environment::places_bilinear`] and the texel is not flat, else `s` itself
    /// (uniform).
    #[inline]
    fn place_in_texel(&self, rows: &latlong::LatLong, x: usize, y: usize, s: Vec2) -> Vec2 {
        if !(self.places_bilinear() && self.texels[y * self.width + x].pdf < 0.0) {
            return s;
        }
        filter::latlong_quadrants(rows, self.width, x, y, |i| own_lum(&self.texels, i)).sample(s)
    }

    /// Whether in-texel coordinates `s` in row `y` are far enough from the texel's edges that
    /// the rounded direction cannot land in a neighbour: then the texel's look-up needs no check.
    /// The margin covers f32 rounding of the direction (and of [`latlong::atan2_f32`]): the
    /// row's cos θ span must dwarf one ulp.
    #[inline]
    fn well_inside(rows: &latlong::LatLong, y: usize, s: Vec2) -> bool {
        const MARGIN: f32 = 0.02;
        let inside = |t: f32| (MARGIN..=1.0 - MARGIN).contains(&t);
        inside(s.x) && inside(s.y) && rows.row_span(y) >= 1e-4
    }
}
