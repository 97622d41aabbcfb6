//! The pure-Rust backend: an `obvhs` binary BVH with the same hit semantics as Embree (closest
//! hit and any hit over `[tnear, tfar]`, back faces included).
//!
//! BVH2 rather than obvhs's CWBVH: the CWBVH node test clamps box entry at t = 1e-4 in absolute
//! units, which loses hits near ray origins in small scenes; BVH2 honours the ray as given.

use std::time::Duration;

use glam::Vec3A;
use obvhs::bvh2::builder::build_bvh2_from_tris;
use obvhs::bvh2::Bvh2;
use obvhs::ray::{Ray as BvhRay, RayHit};
use obvhs::triangle::Triangle;
use obvhs::BvhBuildParams;

use super::{intersect_triangle, refine_hit, Accel, Hit, Ray};
use crate::error::{Error, Result};
use crate::scene::Scene;

/// A BVH2 over every triangle of the scene; global triangle ids map back to (mesh, triangle)
/// through the meshes' running offsets.
pub struct ObvhsAccel<'a> {
    bvh: Bvh2,
    scene: &'a Scene,
    /// offsets[g] = index of mesh g's first triangle in the global numbering; one extra at the end.
    offsets: Vec<u32>,
}

impl<'a> ObvhsAccel<'a> {
    /// Builds the BVH (the scene's triangles are gathered once for the build, then dropped).
    pub fn new(scene: &'a Scene) -> Result<Self> {
        let mut offsets = Vec::with_capacity(scene.meshes.len() + 1);
        let mut tris = Vec::with_capacity(scene.triangle_count());
        for mesh in &scene.meshes {
            offsets.push(tris.len() as u32);
            for i in 0..mesh.indices.len() {
                let [a, b, c] = mesh.triangle(i);
                tris.push(Triangle { v0: a.into(), v1: b.into(), v2: c.into() });
            }
        }
        offsets.push(tris.len() as u32);
        if tris.len() >= u32::MAX as usize {
            return Err(Error::input("scene has too many triangles for 32-bit ids"));
        }
        let mut core = Duration::ZERO;
        let bvh = build_bvh2_from_tris(&tris, BvhBuildParams::medium_build(), &mut core);
        Ok(ObvhsAccel { bvh, scene, offsets })
    }

    #[inline]
    fn locate(&self, global: u32) -> (u32, u32) {
        let g = self.offsets.partition_point(|&o| o <= global) - 1;
        (g as u32, global - self.offsets[g])
    }

    #[inline]
    fn test(&self, ray: &Ray, slot: usize) -> Option<f32> {
        let global = self.bvh.primitive_indices[slot];
        let (g, p) = self.locate(global);
        let [a, b, c] = self.scene.meshes[g as usize].triangle(p as usize);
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
        let (g, p) = self.locate(self.bvh.primitive_indices[hit.primitive_id as usize]);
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
            + self.offsets.len() * 4
    }
}
