//! The light sample of `--strategy product`: resampled importance sampling (Talbot et al. 2005)
//! of the map's direct light by the unshadowed product p̂(ω) = Y(f(ωo, ω)·L(ω))·cos θ, from
//! candidates of two techniques, then one shadow ray towards the chosen one.
//!
//! At a shading point, M_m = [`MAP_CANDIDATES`] candidates x_j come from the map's luminance
//! distribution (density p_m) and M_b = [`BRDF_CANDIDATES`] from the Phong sampler (density p_b).
//! Each gets the weight w_j = p̂(x_j) / (M_m·p_m(x_j) + M_b·p_b(x_j)) (the balance heuristic over
//! the two techniques' counts, as in Bitterli et al. 2020's generalised RIS), one candidate y is
//! chosen with probability w_y / W, W = Σ w_j, and the estimate of the direct light is
//! F(y)·W / p̂(y), F(ω) = f·cos θ·L·V. It goes to the path loop as a light sample of density
//! p̂(y)/W, which [`Paths::direct`] divides by, so no other call site changes.
//!
//! Unbiased: given the candidates, the expectation over the choice is
//! Σ_y (w_y/W)·F(y)·W/p̂(y) = Σ_j F(x_j) / (M_m·p_m(x_j) + M_b·p_b(x_j)), the multi-sample
//! balance-heuristic estimator with M_m samples of p_m and M_b of p_b (Veach 1997, §9.2), whose
//! expectation is ∫F wherever F ≠ 0 implies p̂ > 0 and p_m + p_b > 0. Both hold: p̂ is F without
//! the visibility, and every direction of positive luminance has p_m > 0. Candidates that fall
//! below the surface, or that a sampler returns as zero-weight samples, count with w = 0.
//!
//! Because the BRDF candidates already cover the lobe, a BRDF-sampled continuation that escapes
//! adds nothing of the map (as under `env`): the direct light is counted once, by the resampled
//! sample. The continuation's own direction is the first BRDF candidate (the bounce's sample
//! dimensions 2 and 3), and the first map candidate takes dimensions 0 and 1; the other
//! candidates' uniforms and the choice's are hashed from the path's sample state
//! ([`crate::sampling::Sequence::extra_2d`]), so no other strategy's dimensions change.
//!
//! Cost: every candidate is a map draw or a BRDF draw, a BRDF evaluation and a map look-up, no
//! ray; the map draws and the BRDF candidates' look-ups of the whole batch go to the map
//! together (as the other strategies' light samples do).

use glam::{Vec2, Vec3};

use super::{Live, Paths};
use crate::env::{Draws, EnvSample, Lookups};
use crate::integrator::shading::ShadingPoint;
use crate::{luminance, Rgb};

/// Candidates drawn from the map's luminance distribution per resampled light sample.
pub const MAP_CANDIDATES: usize = 4;

/// Candidates drawn from the BRDF per resampled light sample.
pub const BRDF_CANDIDATES: usize = 4;

/// Candidates per resampled light sample.
const CANDIDATES: usize = MAP_CANDIDATES + BRDF_CANDIDATES;

/// The hash tag of candidate `j` (or of the choice, j = [`CANDIDATES`]) of resampling `r`.
#[inline]
fn tag(r: usize, j: usize) -> u32 {
    (r * (CANDIDATES + 1) + j) as u32
}

/// A BRDF candidate: its world direction, f, cos θ and BRDF density.
#[derive(Clone, Copy)]
struct BrdfCandidate {
    dir: Vec3,
    f: Rgb,
    cos: f32,
    pdf: f32,
}

/// Scratch space of [`Paths::product_samples`], reused from batch to batch.
#[derive(Default)]
pub(super) struct Candidates {
    map_u: Vec<Vec2>,
    normals: Vec<Vec3>,
    draws: Draws,
    map: Vec<Option<EnvSample>>,
    brdf: Vec<Option<BrdfCandidate>>,
    dirs: Vec<Vec3>,
    lookups: Lookups,
    looked: Vec<(Rgb, f32)>,
}

impl Paths<'_> {
    /// `out[k·i + r]` = resampled light sample r of live path i (None where every candidate has
    /// weight zero), its `pdf` the effective density p̂(y)/W (see the module comment); `u` (the
    /// bounce's dimensions) and `shading` are the live paths'.
    pub(super) fn product_samples(
        &self,
        live: &Live,
        u: &[[f32; 4]],
        shading: &[Option<ShadingPoint>],
        k: usize,
        c: &mut Candidates,
        out: &mut Vec<Option<EnvSample>>,
    ) {
        let Candidates { map_u, normals, draws, map, brdf, dirs, lookups, looked } = c;
        let (states, rays) = (&live.sample, &live.ray);
        let importance = self.gather.light_distribution();
        // The candidates' uniforms and draws, for the whole batch.
        map_u.clear();
        normals.clear();
        brdf.clear();
        dirs.clear();
        for (i, sh) in shading.iter().enumerate() {
            let ng = sh.as_ref().map_or(Vec3::ZERO, |sh| sh.ng);
            let wo = sh.as_ref().map(|sh| sh.frame.to_local(-rays[i].dir));
            for r in 0..k {
                for j in 0..MAP_CANDIDATES {
                    map_u.push(match (r, j) {
                        (0, 0) => Vec2::new(u[i][0], u[i][1]),
                        _ => self.seq.extra_2d(&states[i], tag(r, j)),
                    });
                    normals.push(ng);
                }
                for j in 0..BRDF_CANDIDATES {
                    let (Some(sh), Some(wo)) = (sh, wo) else {
                        brdf.push(None);
                        continue;
                    };
                    let v = match (r, j) {
                        (0, 0) => Vec2::new(u[i][2], u[i][3]),
                        _ => self.seq.extra_2d(&states[i], tag(r, MAP_CANDIDATES + j)),
                    };
                    let cand = sh.phong.sample_2d(wo, v).and_then(|bs| {
                        let dir = sh.frame.to_world(bs.wi);
                        // Below the true surface: weight zero, as for the path's own sample.
                        (dir.dot(sh.ng) > 0.0).then_some(BrdfCandidate { dir, f: bs.f, cos: bs.wi.z, pdf: bs.pdf })
                    });
                    if let Some(b) = &cand {
                        dirs.push(b.dir);
                    }
                    brdf.push(cand);
                }
            }
        }
        self.gather.light_samples(self.env, map_u, normals, draws, map);
        self.env.radiance_pdf_many(Some(importance), dirs, lookups, looked);
        // Each resampling's weights and choice.
        let (mm, mb) = (MAP_CANDIDATES as f32, BRDF_CANDIDATES as f32);
        let mut looked = looked.iter();
        out.clear();
        for (i, sh) in shading.iter().enumerate() {
            let wo = sh.as_ref().map(|sh| sh.frame.to_local(-rays[i].dir));
            for r in 0..k {
                let s = i * k + r;
                // (direction, radiance, p̂, w) of each candidate.
                let mut cands = [(Vec3::ZERO, Rgb::ZERO, 0.0f32, 0.0f32); CANDIDATES];
                for (j, es) in map[s * MAP_CANDIDATES..(s + 1) * MAP_CANDIDATES].iter().enumerate() {
                    let (Some(es), Some(sh), Some(wo)) = (es, sh, wo) else { continue };
                    let wi = sh.frame.to_local(es.dir);
                    let (f, pdf_b) = sh.phong.eval_pdf(wo, wi);
                    let target = luminance(f * es.radiance) * wi.z;
                    cands[j] = (es.dir, es.radiance, target, weight(target, mm * es.pdf + mb * pdf_b));
                }
                for (j, b) in brdf[s * BRDF_CANDIDATES..(s + 1) * BRDF_CANDIDATES].iter().enumerate() {
                    let Some(b) = b else { continue };
                    let Some(&(le, pdf_m)) = looked.next() else { continue };
                    let target = luminance(b.f * le) * b.cos;
                    cands[MAP_CANDIDATES + j] = (b.dir, le, target, weight(target, mm * pdf_m + mb * b.pdf));
                }
                let total: f32 = cands.iter().map(|c| c.3).sum();
                if !(total > 0.0 && total.is_finite()) {
                    out.push(None);
                    continue;
                }
                // The choice: the first candidate whose running sum passes ξ·W (the last one with
                // weight, should rounding leave ξ·W above the final sum).
                let xi = self.seq.extra_2d(&states[i], tag(r, CANDIDATES)).x * total;
                let mut run = 0.0;
                let mut chosen = None;
                for c in cands.iter().filter(|c| c.3 > 0.0) {
                    run += c.3;
                    chosen = Some(c);
                    if xi < run {
                        break;
                    }
                }
                out.push(chosen.and_then(|&(dir, radiance, target, _)| {
                    let pdf = target / total;
                    (pdf > 0.0 && pdf.is_finite()).then_some(EnvSample { dir, radiance, pdf })
                }));
            }
        }
    }
}

/// A candidate's resampling weight p̂ / (M_m·p_m + M_b·p_b), 0 where it cannot contribute.
#[inline]
fn weight(target: f32, mixture: f32) -> f32 {
    let w = target / mixture;
    if target > 0.0 && w.is_finite() {
        w
    } else {
        0.0
    }
}
