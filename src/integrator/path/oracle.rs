//! The one-path-at-a-time loop that the batched path layer replaced, kept as a test oracle: it
//! traces each path to its end before starting the next, drawing its sample dimensions one or
//! two at a time (six per hit: light 2, component 1, BRDF 2, roulette 1) with a
//! [`PixelSampler`], so its samples differ from the batch's and the two agree only in
//! expectation. The tests compare them statistically, and check that the comparison catches an
//! oracle with a deliberate defect (no MIS weight on escapes, dropped shadow rays, unweighted
//! light samples), so that it cannot pass vacuously.

use super::*;
use crate::sampling::{PixelSampler, Sampler};

/// A deliberate defect of the oracle, to show that the comparison would catch it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Defect {
    /// The oracle as it is.
    None,
    /// Escapes under `mis` add the map's radiance with weight 1 (double counting).
    NoEscapeWeight,
    /// Light samples are drawn but their shadow rays never traced (direct light lost).
    NoShadowRays,
    /// Light samples under `mis` get weight 1 (double counting).
    NoLightWeight,
    /// Each of a hit's k > 1 light samples weighs as if it were the only one (k-fold counting).
    LightCountIgnored,
}

impl Paths<'_> {
    /// The oracle's [`Paths::radiance`]: one path after another, each to its end.
    pub(super) fn radiance_one_by_one(&self, items: &[WorkItem], out: &mut [Rgb], defect: Defect) {
        self.accel.prepare_thread();
        let s = &self.settings;
        let mut sampler = PixelSampler::new(s.sampler, s.seed, s.spp, s.scramble);
        for (item, l) in items.iter().zip(out.iter_mut()) {
            sampler.start(item.y * s.width + item.x, item.sample);
            let jitter = sampler.next_2d();
            let (origin, dir) =
                s.camera.ray_with(self.half_tan, item.x as f32 + jitter.x, item.y as f32 + jitter.y, s.width, s.height);
            *l = self.trace_one(Ray::new(origin, dir), &mut sampler, defect);
        }
    }

    /// Radiance along one path starting with `ray`.
    fn trace_one(&self, mut ray: Ray, sampler: &mut impl Sampler, defect: Defect) -> Rgb {
        let mis = self.gather.strategy() == super::super::Strategy::Mis;
        let mut beta = Rgb::ONE;
        let mut radiance = Rgb::ZERO;
        let mut depth = 0;
        let mut bsdf_pdf = 0.0f32;
        loop {
            let Some(hit) = self.accel.intersect(&ray) else {
                if let Some((le, w)) = self.gather.on_escape(self.env, ray.dir, depth, bsdf_pdf, 1.0) {
                    let w = if defect == Defect::NoEscapeWeight && mis { 1.0 } else { w };
                    radiance += beta * le * w;
                }
                break;
            };
            depth += 1;
            if depth > self.settings.max_depth {
                break;
            }
            let u_light = sampler.next_2d();
            let u_comp = sampler.next_1d();
            let u_bsdf = sampler.next_2d();
            let u_rr = sampler.next_1d();
            // A hit that draws k > 1 light samples takes the others' uniforms after these.
            let k = self.gather.light_count(depth);
            let u_lights: Vec<Vec2> = std::iter::once(u_light).chain((1..k).map(|_| sampler.next_2d())).collect();
            let Some(sh) = self.surfaces.at(&hit, ray.dir) else { break };
            radiance += beta * sh.le;
            let wo = sh.frame.to_local(-ray.dir);
            for &u in &u_lights {
                let light = self.gather.light_sample(self.env, u);
                let Some(es) = light.filter(|_| defect != Defect::NoShadowRays) else { continue };
                let n = if defect == Defect::LightCountIgnored { 1 } else { k };
                if let Some((shadow, l)) = self.direct(&sh, wo, &es, n) {
                    if !self.accel.occluded(&shadow) {
                        let l = if defect == Defect::NoLightWeight && mis {
                            let wi = sh.frame.to_local(es.dir);
                            sh.phong.eval(wo, wi) * wi.z * es.radiance / (k as f32 * es.pdf)
                        } else {
                            l
                        };
                        radiance += beta * l;
                    }
                }
            }
            let Some(bs) = sh.phong.sample(wo, u_comp, u_bsdf) else { break };
            let wi = sh.frame.to_world(bs.wi);
            if wi.dot(sh.ng) <= 0.0 {
                break;
            }
            beta *= bs.weight;
            bsdf_pdf = bs.pdf;
            if depth >= RR_DEPTH {
                let survive = survival(beta);
                if u_rr >= survive {
                    break;
                }
                beta /= survive;
            }
            ray = Ray::new(sh.p + sh.ng * self.eps, wi);
        }
        radiance
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::{self, Backend};
    use crate::env::Mapping;
    use crate::integrator::{Heuristic, Integrator, Strategy};
    use crate::sampling::SamplerKind;
    use crate::scene::procedural::{ground, uv_sphere, write_glb, MaterialData, SceneSpec};

    /// A glossy sphere and a Lambertian one on a Lambertian ground (shadows, interreflection),
    /// under a sky with a small bright sun, where both strategies of MIS matter.
    fn scene(dir: &std::path::Path) -> Scene {
        let spec = SceneSpec {
            meshes: vec![
                uv_sphere(Vec3::new(-0.45, 0.4, 0.0), 0.4, 16, 32, true, 0),
                uv_sphere(Vec3::new(0.5, 0.35, 0.1), 0.35, 16, 32, true, 1),
                ground(Vec3::ZERO, 3.0, 2),
            ],
            materials: vec![
                MaterialData::phong("glossy", [0.3, 0.25, 0.2], [0.4, 0.4, 0.4], 30.0),
                MaterialData::phong("matte", [0.7, 0.5, 0.3], [0.0; 3], 1.0),
                MaterialData::phong("ground", [0.6, 0.6, 0.6], [0.0; 3], 0.0),
            ],
            camera: Some((Vec3::new(0.0, 1.0, 2.2), Vec3::new(0.0, 0.3, 0.0), 45.0)),
            environment: None,
        };
        let path = dir.join("oracle.glb");
        write_glb(&spec, &path).expect("write");
        Scene::load(&path).expect("load")
    }

    /// A 64×32 sky: blue above, dark below, a broad bright window (8×6 texels) and a sun (4×2
    /// texels), so that both the compensated and the plain distributions have much to sample.
    fn sky() -> Environment {
        let (w, h) = (64, 32);
        let mut t = Vec::with_capacity(w * h);
        for y in 0..h {
            for x in 0..w {
                let up = 1.0 - 2.0 * (y as f32 + 0.5) / h as f32;
                let mut c = if up > 0.0 { Rgb::new(0.4, 0.6, 1.0) * (0.3 + up) } else { Rgb::splat(0.1) };
                if (4..10).contains(&y) && (36..44).contains(&x) {
                    c = Rgb::new(6.0, 5.0, 4.0);
                }
                if (6..8).contains(&y) && (20..24).contains(&x) {
                    c = Rgb::new(80.0, 75.0, 70.0);
                }
                t.push(c);
            }
        }
        Environment::from_texels(w, h, t, Mapping::LatLong, 1.0, 0.0).expect("sky")
    }

    fn items(width: u32, height: u32, spp: u32) -> Vec<WorkItem> {
        let mut v = Vec::new();
        for y in 0..height {
            for x in 0..width {
                v.extend((0..spp).map(|sample| WorkItem { x, y, sample }));
            }
        }
        v
    }

    /// The comparisons' settings: `w`×`h` at `spp` through the scene's camera, independent
    /// samples (whose error is what the z-scores assume), depth 6.
    fn oracle_settings(
        scene: &Scene,
        (strategy, compensate): (Strategy, bool),
        seed: u64,
        (w, h, spp): (u32, u32, u32),
    ) -> Settings {
        let camera = scene.camera(None, 1.0).expect("camera");
        Settings {
            strategy,
            compensate,
            sampler: SamplerKind::Random,
            max_depth: 6,
            seed,
            ..Settings::new(camera, w, h, spp)
        }
    }

    /// Per-block means of luminance and their variances over `blocks`×`blocks` blocks.
    fn block_stats(values: &[Rgb], width: u32, height: u32, spp: u32, blocks: u32) -> Vec<(f64, f64)> {
        let mut acc = vec![(0.0f64, 0.0f64, 0usize); (blocks * blocks) as usize];
        for (k, l) in values.iter().enumerate() {
            let pixel = k as u32 / spp;
            let (x, y) = (pixel % width, pixel / width);
            let b = ((y * blocks / height) * blocks + x * blocks / width) as usize;
            let v = crate::luminance(*l) as f64;
            acc[b].0 += v;
            acc[b].1 += v * v;
            acc[b].2 += 1;
        }
        acc.iter()
            .map(|&(s, q, n)| {
                let n = n as f64;
                let mean = s / n;
                (mean, ((q / n - mean * mean) * n / (n - 1.0)).max(0.0) / n)
            })
            .collect()
    }

    /// The largest |z| of the block-mean differences of two renders.
    fn worst_z(a: &[(f64, f64)], b: &[(f64, f64)]) -> f64 {
        a.iter().zip(b).map(|(a, b)| (a.0 - b.0).abs() / (a.1 + b.1).sqrt().max(1e-12)).fold(0.0, f64::max)
    }

    #[test]
    fn batched_paths_agree_with_the_one_by_one_oracle_and_the_comparison_has_power() {
        let dir = tempfile::tempdir().expect("tempdir");
        let scene = scene(dir.path());
        let acc = accel::build(&scene, Backend::default()).expect("accel");
        let env = sky();
        let (w, h, spp) = (24, 24, 256);
        for (strategy, compensate) in
            [(Strategy::Mis, true), (Strategy::Mis, false), (Strategy::Env, false), (Strategy::Bsdf, false)]
        {
            let settings = oracle_settings(&scene, (strategy, compensate), 11, (w, h, spp));
            let gather = Gathering::new(strategy, Heuristic::Power, compensate, &env);
            let paths = Paths::new(&scene, acc.as_ref(), &env, gather, settings);
            let items = items(w, h, spp);
            let mut batched = vec![Rgb::ZERO; items.len()];
            let mut rays = RayCounts::default();
            for (i, o) in items.chunks(1024).zip(batched.chunks_mut(1024)) {
                paths.radiance(i, o, &mut vec![FirstHit::default(); i.len()], &mut rays);
            }
            let b = block_stats(&batched, w, h, spp, 4);
            let run = |defect| {
                let mut out = vec![Rgb::ZERO; items.len()];
                paths.radiance_one_by_one(&items, &mut out, defect);
                block_stats(&out, w, h, spp, 4)
            };
            // 16 blocks: |z| < 4.5 holds for all of them but with probability ~10⁻⁴ by chance.
            let z = worst_z(&b, &run(Defect::None));
            eprintln!("{strategy} compensated {compensate}: oracle |z| {z:.2}");
            assert!(z < 4.5, "{strategy} (compensated {compensate}): batch and oracle differ, worst |z| = {z:.2}");
            let defects: &[Defect] = match strategy {
                Strategy::Mis => &[Defect::NoEscapeWeight, Defect::NoShadowRays, Defect::NoLightWeight],
                Strategy::Env => &[Defect::NoShadowRays],
                // The one-path oracle has no resampling: product is tested against quadrature.
                Strategy::Bsdf | Strategy::Product => &[],
            };
            for &d in defects {
                let z = worst_z(&b, &run(d));
                eprintln!("  {d:?}: |z| {z:.2}");
                assert!(z > 8.0, "{strategy}: the comparison misses {d:?} (worst |z| = {z:.2})");
            }
        }
    }

    #[test]
    fn several_light_samples_at_the_first_hit_agree_with_one_and_the_comparison_has_power() {
        let dir = tempfile::tempdir().expect("tempdir");
        let scene = scene(dir.path());
        let acc = accel::build(&scene, Backend::default()).expect("accel");
        let env = sky();
        let (w, h, spp) = (24, 24, 128);
        let items = items(w, h, spp);
        for (strategy, compensate) in [(Strategy::Mis, true), (Strategy::Env, false)] {
            let settings = oracle_settings(&scene, (strategy, compensate), 5, (w, h, spp));
            let paths = |k: u32| {
                let gather = Gathering::new(strategy, Heuristic::Power, compensate, &env).with_first_hit_samples(k);
                Paths::new(&scene, acc.as_ref(), &env, gather, settings.clone())
            };
            let batched = |k: u32| {
                let mut out = vec![Rgb::ZERO; items.len()];
                let mut rays = RayCounts::default();
                paths(k).radiance(&items, &mut out, &mut vec![FirstHit::default(); items.len()], &mut rays);
                (block_stats(&out, w, h, spp, 4), rays)
            };
            let (three, rays3) = batched(3);
            let (_, rays1) = batched(1);
            // Two more shadow rays per first hit that can see the sky, at most.
            assert!(rays3.shadow > rays1.shadow && rays3.shadow <= rays1.shadow + 2 * rays1.camera);
            let oracle = |k: u32, defect| {
                let mut out = vec![Rgb::ZERO; items.len()];
                paths(k).radiance_one_by_one(&items, &mut out, defect);
                block_stats(&out, w, h, spp, 4)
            };
            for k in [1, 3] {
                let z = worst_z(&three, &oracle(k, Defect::None));
                eprintln!("{strategy}: 3 light samples against the oracle's {k}: |z| {z:.2}");
                assert!(z < 4.5, "{strategy}: 3 light samples and the oracle's {k} differ, worst |z| = {z:.2}");
            }
            let z = worst_z(&three, &oracle(3, Defect::LightCountIgnored));
            eprintln!("  LightCountIgnored: |z| {z:.2}");
            assert!(z > 8.0, "{strategy}: the comparison misses LightCountIgnored (worst |z| = {z:.2})");
        }
    }

    #[test]
    fn radiance_is_the_same_for_any_batch_split_and_thread_count() {
        let dir = tempfile::tempdir().expect("tempdir");
        let scene = scene(dir.path());
        let env = sky();
        let (w, h, spp) = (16, 16, 8);
        let camera = scene.camera(None, 1.0).expect("camera");
        let settings = Settings { max_depth: 8, ..Settings::new(camera, w, h, spp) };
        for &backend in accel::COMPILED {
            let acc = accel::build(&scene, backend).expect("accel");
            let gather = Gathering::new(settings.strategy, settings.heuristic, settings.compensate, &env);
            let paths = Paths::new(&scene, acc.as_ref(), &env, gather, settings.clone());
            let items = items(w, h, spp);
            let split = |chunk: usize| {
                let mut out = vec![Rgb::ZERO; items.len()];
                let mut rays = RayCounts::default();
                for (i, o) in items.chunks(chunk).zip(out.chunks_mut(chunk)) {
                    paths.radiance(i, o, &mut vec![FirstHit::default(); i.len()], &mut rays);
                }
                (out, rays)
            };
            let (whole, rays) = split(items.len());
            assert!(rays.shadow > 0 && rays.bounce > 0);
            for chunk in [16, 7, 1000] {
                let (parts, r) = split(chunk);
                assert_eq!(r, rays, "{backend}: chunks of {chunk}");
                assert!(
                    whole
                        .iter()
                        .zip(&parts)
                        .all(|(a, b)| a.to_array().map(f32::to_bits) == b.to_array().map(f32::to_bits)),
                    "{backend}: chunks of {chunk} changed a radiance"
                );
            }
            // And through the tile layer, with one and with two threads.
            let films: Vec<_> = [1, 2]
                .iter()
                .map(|&threads| {
                    let s = Settings { threads, ..settings.clone() };
                    Integrator::new(&scene, acc.as_ref(), &env, s)
                        .expect("integrator")
                        .render(&|_, _| {})
                        .expect("render")
                        .film
                })
                .collect();
            assert!(films[0] == films[1], "{backend}: the thread count changed the image");
        }
    }
}
