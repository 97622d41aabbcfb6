//! The pure-Rust backend: an `obvhs` binary BVH with the same hit semantics as Embree (closest
//! hit and any hit over `[tnear, tfar]`, back faces included).
//!
//! BVH2 rather than obvhs's CWBVH: the CWBVH node test clamps box entry at t = 1e-4 in absolute
//! units, which loses hits near ray origins in small scenes; BVH2 honours the ray as given.

use std::time::Duration;

use glam::{Vec3, Vec3A};
use obvhs::bvh2::builder::build_bvh2_from_tris;
use obvhs::bvh2::Bvh2;
use obvhs::ray::{Ray as BvhRay, RayHit};
use obvhs::triangle::Triangle;
use obvhs::BvhBuildParams;

use super::{intersect_triangle, refine_hit, Accel, Hit, Ray};
use crate::error::{Error, Result};
use crate::scene::Scene;

/// A BVH2 over every triangle of the scene. The triangles are copied once into BVH leaf order
/// so that a leaf test reads one contiguous record instead of chasing vertex indices.
pub struct ObvhsAccel<'a> {
    bvh: Bvh2,
    scene: &'a Scene,
    /// Corners of the triangle in each BVH primitive slot.
    tris: Vec<[Vec3; 3]>,
    /// (mesh, triangle) of each slot.
    ids: Vec<(u32, u32)>,
}

/// The build preset, chosen by measurement: on the 1M-triangle bench mesh the fast, medium, slow
/// and very-slow presets traced bounce rays within 5 % of each other (0.80–0.86 Mrays/s, three
/// alternating rounds), so the fastest build (0.39 s, vs 0.47–0.56, 0.95–1.00 and 2.8 s) wins.
pub const PRESET: fn() -> BvhBuildParams = BvhBuildParams::fast_build;

impl<'a> ObvhsAccel<'a> {
    /// Builds the BVH (the scene's triangles are gathered once for the build, then dropped).
    pub fn new(scene: &'a Scene) -> Result<Self> {
        let mut tris = Vec::with_capacity(scene.triangle_count());
        let mut ids = Vec::with_capacity(scene.triangle_count());
        for (g, mesh) in scene.meshes.iter().enumerate() {
            for i in 0..mesh.indices.len() {
                let [a, b, c] = mesh.triangle(i);
                tris.push(Triangle { v0: a.into(), v1: b.into(), v2: c.into() });
                ids.push((g as u32, i as u32));
            }
        }
        if tris.len() >= u32::MAX as usize {
            return Err(Error::input("scene has too many triangles for 32-bit ids"));
        }
        let mut core = Duration::ZERO;
        let bvh = build_bvh2_from_tris(&tris, PRESET(), &mut core);
        let ordered: Vec<[Vec3; 3]> = bvh
            .primitive_indices
            .iter()
            .map(|&i| {
                let t = &tris[i as usize];
                [t.v0.into(), t.v1.into(), t.v2.into()]
            })
            .collect();
        let ids = bvh.primitive_indices.iter().map(|&i| ids[i as usize]).collect();
        Ok(ObvhsAccel { bvh, scene, tris: ordered, ids })
    }

    #[inline]
    fn test(&self, ray: &Ray, slot: usize) -> Option<f32> {
        let [a, b, c] = self.tris[slot];
        intersect_triangle(ray, a, b, c).map(|(t, _, _)| t)
    }

    fn bvh_ray(ray: &Ray) -> BvhRay {
        BvhRay::new(Vec3A::from(ray.org), Vec3A::from(ray.dir), ray.tnear, ray.tfar)
    }
}

impl Accel for ObvhsAccel<'_> {
    fn intersect(&self, ray: &Ray) -> Option<Hit> {
        let mut hit = RayHit::none();
        let mut seg = *ray;
        let found = self.bvh.ray_traverse(Self::bvh_ray(ray), &mut hit, |r, slot| {
            seg.tfar = r.tmax;
            self.test(&seg, slot).unwrap_or(f32::INFINITY)
        });
        if !found {
            return None;
        }
        let (g, p) = self.ids[hit.primitive_id as usize];
        refine_hit(&self.scene.meshes[g as usize], g, p, ray)
    }

    fn occluded(&self, ray: &Ray) -> bool {
        !self.bvh.ray_traverse_miss(Self::bvh_ray(ray), |_, slot| self.test(ray, slot).unwrap_or(f32::INFINITY))
    }

    fn name(&self) -> &'static str {
        "obvhs"
    }

    fn memory_bytes(&self) -> usize {
        std::mem::size_of_val(self.bvh.nodes.as_slice())
            + std::mem::size_of_val(self.bvh.primitive_indices.as_slice())
            + std::mem::size_of_val(self.tris.as_slice())
            + std::mem::size_of_val(self.ids.as_slice())
    }
}
