//! Radiance and pdf look-ups of directions on an [`Environment`], one at a time and in batches
//! ([`Lookups`]): the texel a direction falls in, its radiance as the map's filter reads it, and
//! the density of either sampling distribution there.

use glam::Vec3;

use super::latlong;
use super::mapping::Layout;
use super::texel::TexelPoint;
use super::{filter, Environment, Filter, Importance, Mapping};
use crate::sampling::bilinear::bilerp;
use crate::{luminance, Rgb};

/// Scratch space of [`Environment::radiance_pdf_many`]: where each direction falls in the map.
#[derive(Default)]
pub struct Lookups {
    texels: Vec<u32>,
    /// Each direction's point in its texel and its map-frame cos θ.
    points: latlong::Points,
}

impl Lookups {
    /// Bytes per direction looked up.
    pub const BYTES_PER_ITEM: usize = std::mem::size_of::<u32>() + latlong::Points::BYTES_PER_ITEM;
}

impl Environment {
    /// Radiance from world direction `dir`: at d_map = R_y(rotate)·dir, the texel it falls in
    /// (`nearest`) or the bilinear interpolation of texel centres (`bilinear`), times scale.
    pub fn radiance(&self, dir: Vec3) -> Rgb {
        if let Some(t) = self.constant() {
            return t.radiance;
        }
        self.radiance_in_map_frame(self.to_map * dir)
    }

    /// (`radiance(dir)`, `pdf(dir)`) from one texel lookup: what an escaping BRDF-sampled ray
    /// needs for its MIS weight.
    #[inline]
    pub fn radiance_pdf(&self, dir: Vec3) -> (Rgb, f32) {
        self.radiance_pdf_of(Importance::Luminance, dir)
    }

    /// (`radiance(dir)`, `pdf_of(importance, dir)`) from one texel lookup.
    #[inline]
    pub fn radiance_pdf_of(&self, importance: Importance, dir: Vec3) -> (Rgb, f32) {
        let sampled = self.distribution(importance).is_some();
        if let Some(t) = self.constant() {
            return (t.radiance, if sampled { self.texel_pdf(importance, 0) } else { 0.0 });
        }
        let d = self.to_map * dir;
        if let (Layout::LatLong(rows), true) = (&self.layout, sampled && self.places_bilinear()) {
            return self.bilinear_latlong_radiance_pdf(importance, rows, d);
        }
        let (x, y, radiance) = match self.filter {
            Filter::Nearest => {
                let (x, y) = self.mapping.texel(d, self.width, self.height);
                (x, y, self.texels[y * self.width + x].radiance)
            }
            Filter::Bilinear => {
                let p = self.mapping.texel_point(d, self.width, self.height);
                (p.x, p.y, self.radiance_at(p))
            }
        };
        let i = y * self.width + x;
        if !sampled {
            (radiance, 0.0)
        } else if self.mapping == Mapping::LatLong {
            (radiance, self.texel_pdf(importance, i))
        } else {
            (radiance, self.pdf_in_map_frame(importance, d, x, y))
        }
    }

    /// Density of [`Environment::sample`] per unit solid angle at world direction `dir`:
    /// p(u,v)/|dω/d(u,v)| (latlong: P(texel)/Ω(texel)); 0 without a distribution.
    pub fn pdf(&self, dir: Vec3) -> f32 {
        self.pdf_of(Importance::Luminance, dir)
    }

    /// Density of [`Environment::sample_from`] with `importance` at world direction `dir`.
    pub fn pdf_of(&self, importance: Importance, dir: Vec3) -> f32 {
        if self.distribution(importance).is_none() {
            return 0.0;
        }
        self.radiance_pdf_of(importance, dir).1
    }

    /// (`radiance(d)`, `pdf_of(importance, d)`) of every direction in `dirs` into `out`, or
    /// (`radiance(d)`, 0) when `importance` is None (no pdf wanted, none computed): the texels of
    /// all first (straight-line arithmetic), then their values (independent loads, many cache
    /// misses in flight at once); `scratch` is scratch space.
    pub fn radiance_pdf_many(
        &self,
        importance: Option<Importance>,
        dirs: &[Vec3],
        scratch: &mut Lookups,
        out: &mut Vec<(Rgb, f32)>,
    ) {
        out.clear();
        let rows = match &self.layout {
            Layout::LatLong(rows) if self.constant().is_none() && self.texels.len() <= u32::MAX as usize => rows,
            _ => {
                out.extend(dirs.iter().map(|&d| match importance {
                    Some(importance) => self.radiance_pdf_of(importance, d),
                    None => (self.radiance(d), 0.0),
                }));
                return;
            }
        };
        let sampled = importance.filter(|&i| self.distribution(i).is_some());
        if self.filter == Filter::Bilinear {
            let points = &mut scratch.points;
            latlong::texel_points(dirs, self.to_map, self.width, self.height, points);
            self.touch(points, sampled);
            out.extend((0..points.len()).map(|i| {
                let p = points.get(i);
                let Some(importance) = sampled else {
                    return (self.bilinear_latlong(rows, p), 0.0);
                };
                let (radiance, q) = self.bilinear_latlong_q(rows, p, points.cos_theta[i]);
                (radiance, Self::placed_pdf(self.texel_pdf(importance, p.y * self.width + p.x), q))
            }));
            return;
        }
        let texels = &mut scratch.texels;
        texels.clear();
        texels.extend(dirs.iter().map(|&d| {
            let (x, y) = latlong::texel(self.to_map * d, self.width, self.height);
            (y * self.width + x) as u32
        }));
        out.extend(texels.iter().map(|&i| {
            let i = i as usize;
            (self.texels[i].radiance, sampled.map_or(0.0, |importance| self.texel_pdf(importance, i)))
        }));
    }

    /// The pdf of `importance` at map-frame direction `d`, which lies in texel (x, y).
    pub(super) fn pdf_in_map_frame(&self, importance: Importance, d: Vec3, x: usize, y: usize) -> f32 {
        let Some(dist) = self.distribution(importance) else {
            return 0.0;
        };
        let p = dist.pmf_f64(x, y);
        if p <= 0.0 {
            return 0.0;
        }
        self.layout.pdf(p, d, x, y) as f32
    }

    /// The radiance from map-frame direction `d` as the map's filter reads it.
    #[inline]
    pub(super) fn radiance_in_map_frame(&self, d: Vec3) -> Rgb {
        match (self.filter, &self.layout) {
            (Filter::Nearest, _) => {
                let (x, y) = self.mapping.texel(d, self.width, self.height);
                self.texels[y * self.width + x].radiance
            }
            (Filter::Bilinear, Layout::LatLong(rows)) => {
                self.bilinear_latlong(rows, latlong::texel_point(d, self.width, self.height))
            }
            (Filter::Bilinear, _) => self.radiance_at(self.mapping.texel_point(d, self.width, self.height)),
        }
    }

    /// The radiance at map-frame point `p` as the map's filter reads it.
    #[inline]
    fn radiance_at(&self, p: TexelPoint) -> Rgb {
        filter::radiance(self.filter, &self.layout, self.width, p, |i| self.texels[i].radiance)
    }

    /// [`filter::bilinear`] of a lat-long map at `p`, where no neighbour is ever missing
    /// (columns wrap, rows clamp): the same taps summed in the same order, so the same bits,
    /// without the mapping's dispatch or the renormalisation's bookkeeping in the loop.
    #[inline]
    pub(super) fn bilinear_latlong(&self, rows: &latlong::LatLong, p: TexelPoint) -> Rgb {
        let [own, rest @ ..] = filter::taps(p);
        let mut sum = self.texels[p.y * self.width + p.x].radiance * own.2;
        for (dx, dy, w) in rest {
            // As in `filter::bilinear`: a zero weight reads no neighbour.
            if w != 0.0 {
                let (x, y) = rows.neighbour(p.x, p.y, dx, dy);
                sum += self.texels[y * self.width + x].radiance * w;
            }
        }
        sum
    }

    /// [`Environment::bilinear_latlong`] at `p` with q, the placement's unnormalised density
    /// there (the bilinear luminance's quarter through the four taps' nodes, at in-texel y from
    /// `cos_theta`): the radiance is the same bits, and the pdf is
    /// [`Environment::placed_pdf`] of the texel's stored pdf and q.
    #[inline]
    pub(super) fn bilinear_latlong_q(&self, rows: &latlong::LatLong, p: TexelPoint, cos_theta: f32) -> (Rgb, f32) {
        let [own, rest @ ..] = filter::taps(p);
        let texel = self.texels[p.y * self.width + p.x].radiance;
        let mut sum = texel * own.2;
        let mut l = [0.0f32; 3];
        for (k, (dx, dy, w)) in rest.into_iter().enumerate() {
            let (x, y) = rows.neighbour(p.x, p.y, dx, dy);
            let r = self.texels[y * self.width + x].radiance;
            if w != 0.0 {
                sum += r * w;
            }
            l[k] = luminance(r);
        }
        let c = luminance(texel);
        let tx = (2.0 * p.fx - 1.0).abs().min(1.0);
        let (m, sy) = (rows.row_mid(p.y), rows.in_texel_y(p.y, cos_theta));
        // The quarter is the taps' (by fy); t runs from the centre line to the texel's edge.
        let ty = if p.fy < 0.5 { (m - sy) / m } else { (sy - m) / (1.0 - m) }.clamp(0.0, 1.0);
        let q = bilerp(c, 0.5 * (c + l[0]), 0.5 * (c + l[1]), 0.25 * (c + l[0] + l[1] + l[2]), tx, ty);
        (sum, q)
    }

    /// The pdf at a point with placement density `q` in a texel whose stored pdf is `stored`
    /// (of either importance): a placed texel's (stored < 0) is −stored·q, a flat one's stored.
    #[inline]
    pub(super) fn placed_pdf(stored: f32, q: f32) -> f32 {
        if stored < 0.0 {
            -stored * q
        } else {
            stored
        }
    }

    /// (radiance, pdf of `importance`) at map-frame direction `d` of a map that
    /// [`Environment::places_bilinear`]: the one look-up both a light sample and
    /// `radiance_pdf_of` use, so that they agree bit for bit.
    #[inline]
    pub(super) fn bilinear_latlong_radiance_pdf(
        &self,
        importance: Importance,
        rows: &latlong::LatLong,
        d: Vec3,
    ) -> (Rgb, f32) {
        let p = latlong::texel_point(d, self.width, self.height);
        let (radiance, q) = self.bilinear_latlong_q(rows, p, d.y);
        (radiance, Self::placed_pdf(self.texel_pdf(importance, p.y * self.width + p.x), q))
    }

    /// Loads, and throws away, the lines a bilinear look-up at each of `points` will read: its
    /// texel, the other row's tap and (under `importance`) the stored pdf. Why: escaped rays go
    /// anywhere on a map that does not fit in L2, and in the look-up loop each load waits behind
    /// the previous look-up's arithmetic, so few misses are in flight; in this loop nothing else
    /// is, and the look-ups then find their lines in cache. It changes no value. The escapes of
    /// BRDF samples on a frame-filling sphere under the 1024×512 courtyard map took 25 % less time
    /// (three alternating runs; whole renders of the peers' sphere_env 2 %, sphere_plane_env 3 %);
    /// a pass like it before the light samples' placement gained nothing measurable.
    #[inline]
    fn touch(&self, points: &latlong::Points, importance: Option<Importance>) {
        let (w, last_row) = (self.width, self.height - 1);
        let mut bits = 0u32;
        for i in 0..points.len() {
            let (x, y) = (points.x[i] as usize, points.y[i] as usize);
            let other = if points.fy[i] < 0.5 { y.saturating_sub(1) } else { (y + 1).min(last_row) };
            bits |= self.texels[y * w + x].pdf.to_bits() | self.texels[other * w + x].pdf.to_bits();
            if let Some(importance) = importance {
                bits |= self.texel_pdf(importance, y * w + x).to_bits();
            }
        }
        std::hint::black_box(bits);
    }
}
