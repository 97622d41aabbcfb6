//! Intel Embree through our own bindgen bindings: the only module with `unsafe` and raw pointers.
//!
//! One device per process; every Embree error reaches us through the device's error callback and
//! becomes a Rust error. Scene buffers are shared with Embree, not copied.

#![allow(unsafe_code)]

use std::ffi::{c_char, c_void, CStr};
use std::ptr;
use std::sync::atomic::{AtomicI64, Ordering};
use std::sync::{Mutex, OnceLock};

use glam::Vec3;

use super::{refine_hit, Accel, Hit, Ray};
use crate::error::{Error, Result};
use crate::scene::Scene;

#[allow(non_camel_case_types, non_snake_case, non_upper_case_globals, dead_code, clippy::all)]
mod sys {
    include!(concat!(env!("OUT_DIR"), "/embree_bindings.rs"));
}

/// `RTC_INVALID_GEOMETRY_ID`, a macro bindgen drops.
const INVALID_ID: u32 = u32::MAX;

struct Device(sys::RTCDevice);
// SAFETY: Embree devices are thread-safe by design; the handle is only a reference-counted pointer.
unsafe impl Send for Device {}
unsafe impl Sync for Device {}

static DEVICE: OnceLock<std::result::Result<Device, String>> = OnceLock::new();
static LAST_ERROR: Mutex<Option<String>> = Mutex::new(None);
static BYTES: AtomicI64 = AtomicI64::new(0);

unsafe extern "C" fn on_error(_user: *mut c_void, code: sys::RTCError, message: *const c_char) {
    let text = if message.is_null() {
        String::new()
    } else {
        // SAFETY: Embree passes a NUL-terminated string valid for the duration of the call.
        unsafe { CStr::from_ptr(message) }.to_string_lossy().into_owned()
    };
    if let Ok(mut slot) = LAST_ERROR.lock() {
        // The first error is the cause; later ones are its consequences.
        slot.get_or_insert_with(|| describe(code, &text));
    }
}

/// A sentence for an Embree error code and its message.
fn describe(code: sys::RTCError, text: &str) -> String {
    use sys::RTCError::*;
    let what = match code {
        RTC_ERROR_OUT_OF_MEMORY => "Embree ran out of memory",
        RTC_ERROR_UNSUPPORTED_CPU => "Embree does not support this CPU (it needs SSE2 at least)",
        RTC_ERROR_INVALID_ARGUMENT => "Embree rejected an argument",
        RTC_ERROR_INVALID_OPERATION => "Embree rejected an operation",
        RTC_ERROR_CANCELLED => "Embree's BVH build was cancelled",
        _ => "Embree failed",
    };
    let text = text.trim();
    if text.is_empty() {
        format!("{what} ({code:?})")
    } else {
        format!("{what}: {text} ({code:?})")
    }
}

unsafe extern "C" fn on_memory(_user: *mut c_void, bytes: isize, _post: bool) -> bool {
    BYTES.fetch_add(bytes as i64, Ordering::Relaxed);
    true
}

/// The error the callback recorded since the last call, else the device's own error code.
fn take_error(dev: sys::RTCDevice) -> Option<String> {
    let recorded = LAST_ERROR.lock().ok().and_then(|mut e| e.take());
    // SAFETY: dev is a live device or null (which asks for device-creation errors); the call
    // only reads and clears its error code.
    let code = unsafe { sys::rtcGetDeviceError(dev) };
    recorded.or_else(|| (code != sys::RTCError::RTC_ERROR_NONE).then(|| describe(code, "")))
}

/// An Embree version as (major, minor, patch).
pub type Version = (u32, u32, u32);

/// The version of the Embree headers this binary was compiled against.
pub const HEADERS: Version = (sys::RTC_VERSION_MAJOR, sys::RTC_VERSION_MINOR, sys::RTC_VERSION_PATCH);

/// Ok when a binary built against `headers` may call the library `loaded`: the same major and
/// minor version. Struct layouts change between minor versions (Embree 4.3 added `instPrimID`
/// to `RTCHit`, so 4.2 headers with a 4.3 library write past every `RTCRayHit` on our stack).
pub fn check_version(headers: Version, loaded: Version) -> std::result::Result<(), String> {
    if (headers.0, headers.1) == (loaded.0, loaded.1) {
        return Ok(());
    }
    let v = |x: Version| format!("{}.{}.{}", x.0, x.1, x.2);
    Err(format!(
        "embrace was built against the Embree {} headers but loaded the Embree {} library, whose \
         data layouts differ; rebuild it against the installed Embree: \
         `cargo clean -p embrace && cargo build --release` (with your --features)",
        v(headers),
        v(loaded)
    ))
}

fn device() -> Result<sys::RTCDevice> {
    let dev = DEVICE.get_or_init(|| {
        // SAFETY: a null config string asks for the defaults.
        let d = unsafe { sys::rtcNewDevice(ptr::null()) };
        if d.is_null() {
            let why = take_error(ptr::null_mut()).unwrap_or_else(|| "unknown error".into());
            return Err(format!("cannot start Embree: {why}"));
        }
        // SAFETY: d is a live device; the callbacks are 'static functions.
        unsafe {
            sys::rtcSetDeviceErrorFunction(d, Some(on_error), ptr::null_mut());
            sys::rtcSetDeviceMemoryMonitorFunction(d, Some(on_memory), ptr::null_mut());
        }
        check_version(HEADERS, loaded_version(d))?;
        Ok(Device(d))
    });
    match dev {
        Ok(d) => Ok(d.0),
        Err(e) => Err(Error::internal(e)),
    }
}

fn loaded_version(d: sys::RTCDevice) -> Version {
    // SAFETY: d is a live device; the property is a plain integer query.
    let v = unsafe { sys::rtcGetDeviceProperty(d, sys::RTCDeviceProperty::RTC_DEVICE_PROPERTY_VERSION) };
    let v = v.max(0) as u32;
    (v / 10000, (v / 100) % 100, v % 100)
}

/// The linked Embree's version, e.g. "3.13.5".
pub fn version() -> Option<String> {
    let (major, minor, patch) = loaded_version(device().ok()?);
    Some(format!("{major}.{minor}.{patch}"))
}

/// Sets flush-to-zero and denormals-are-zero in MXCSR for the calling thread, as Embree asks.
pub fn set_ftz_daz() {
    #[cfg(target_arch = "x86_64")]
    {
        let mut csr: u32 = 0;
        // SAFETY: stmxcsr/ldmxcsr only read and write the calling thread's SSE control register.
        unsafe {
            std::arch::asm!("stmxcsr [{}]", in(reg) &mut csr, options(nostack));
            csr |= 0x8040; // FTZ (bit 15) | DAZ (bit 6)
            std::arch::asm!("ldmxcsr [{}]", in(reg) &csr, options(nostack, readonly));
        }
    }
}

/// An Embree scene over the scene's meshes, one triangle geometry per glTF primitive.
pub struct EmbreeAccel<'a> {
    scene: sys::RTCScene,
    meshes: &'a Scene,
    bytes: usize,
    /// Padded copies of the position arrays that lack the spare element Embree needs; their heap
    /// buffers, which Embree reads, stay put for the accelerator's life.
    _copies: Vec<Option<Vec<Vec3>>>,
}

// SAFETY: a committed Embree scene is immutable and may be traversed from any number of threads.
unsafe impl Send for EmbreeAccel<'_> {}
unsafe impl Sync for EmbreeAccel<'_> {}

impl<'a> EmbreeAccel<'a> {
    /// Builds and commits the BVH; Embree reads the scene's vertex and index arrays in place.
    pub fn new(scene: &'a Scene) -> Result<Self> {
        let dev = device()?;
        set_ftz_daz();
        take_error(dev);
        let before = BYTES.load(Ordering::Relaxed);
        // Embree reads vertices with 16-byte loads, so each shared positions array needs one
        // initialised spare element after its end: the mesh's own when it has it, else a copy.
        let copies: Vec<Option<Vec<Vec3>>> = scene
            .meshes
            .iter()
            .map(|m| m.padded_positions().is_none().then(|| crate::scene::padded(m.positions.clone())))
            .collect();
        let positions: Vec<&[Vec3]> =
            scene.meshes.iter().zip(&copies).map(|(m, c)| c.as_deref().unwrap_or(&m.positions)).collect();
        // SAFETY: dev is live; every handle created here is released in Drop or right after
        // attaching; the shared buffers (`positions`, each with its spare element, and the
        // indices) outlive the scene because of the 'a borrow and `_copies`.
        let handle = unsafe {
            let s = sys::rtcNewScene(dev);
            if s.is_null() {
                return Err(Error::internal(take_error(dev).unwrap_or_else(|| "rtcNewScene failed".into())));
            }
            for (id, (mesh, pos)) in scene.meshes.iter().zip(&positions).enumerate() {
                let g = sys::rtcNewGeometry(dev, sys::RTCGeometryType_RTC_GEOMETRY_TYPE_TRIANGLE);
                if g.is_null() {
                    sys::rtcReleaseScene(s);
                    return Err(Error::internal(take_error(dev).unwrap_or_else(|| "rtcNewGeometry failed".into())));
                }
                let idx = &mesh.indices;
                sys::rtcSetSharedGeometryBuffer(
                    g,
                    sys::RTCBufferType_RTC_BUFFER_TYPE_VERTEX,
                    0,
                    sys::RTCFormat_RTC_FORMAT_FLOAT3,
                    pos.as_ptr() as *const c_void,
                    0,
                    12,
                    pos.len(),
                );
                sys::rtcSetSharedGeometryBuffer(
                    g,
                    sys::RTCBufferType_RTC_BUFFER_TYPE_INDEX,
                    0,
                    sys::RTCFormat_RTC_FORMAT_UINT3,
                    idx.as_ptr() as *const c_void,
                    0,
                    12,
                    idx.len(),
                );
                if scene.cutout(id as u32).is_some() {
                    // Only masked geometry pays for the filter; the scene outlives the Embree
                    // scene (the 'a borrow), so the pointer stays valid for every query.
                    sys::rtcSetGeometryUserData(g, scene as *const Scene as *mut c_void);
                    sys::rtcSetGeometryIntersectFilterFunction(g, Some(cut_out_filter));
                    sys::rtcSetGeometryOccludedFilterFunction(g, Some(cut_out_filter));
                }
                sys::rtcCommitGeometry(g);
                sys::rtcAttachGeometryByID(s, g, id as u32);
                sys::rtcReleaseGeometry(g);
            }
            sys::rtcCommitScene(s);
            if let Some(e) = take_error(dev) {
                sys::rtcReleaseScene(s);
                let what = format!("{e} (building the BVH of {} triangles)", scene.triangle_count());
                return Err(Error::internal(what));
            }
            s
        };
        let bytes = (BYTES.load(Ordering::Relaxed) - before).max(0) as usize;
        Ok(EmbreeAccel { scene: handle, meshes: scene, bytes, _copies: copies })
    }

    fn ray_hit(ray: &Ray) -> sys::RTCRayHit {
        let mut rh = sys::RTCRayHit::default();
        rh.ray.org_x = ray.org.x;
        rh.ray.org_y = ray.org.y;
        rh.ray.org_z = ray.org.z;
        rh.ray.dir_x = ray.dir.x;
        rh.ray.dir_y = ray.dir.y;
        rh.ray.dir_z = ray.dir.z;
        rh.ray.tnear = ray.tnear;
        rh.ray.tfar = ray.tfar;
        rh.ray.mask = u32::MAX;
        rh.hit.geomID = INVALID_ID;
        rh.hit.primID = INVALID_ID;
        rh.hit.instID[0] = INVALID_ID;
        rh
    }

    #[cfg(embree3)]
    fn context(flags: sys::RTCIntersectContextFlags) -> sys::RTCIntersectContext {
        // rtcInitIntersectContext is force-inlined C, so bindgen emits nothing for it.
        let mut ctx = sys::RTCIntersectContext { flags, filter: None, ..Default::default() };
        for id in ctx.instID.iter_mut() {
            *id = INVALID_ID;
        }
        ctx
    }

    fn raw_intersect(&self, rh: &mut sys::RTCRayHit) {
        // SAFETY: the scene is committed; rh is a properly aligned RTCRayHit owned by the caller.
        #[cfg(embree3)]
        unsafe {
            let mut ctx = Self::context(sys::RTCIntersectContextFlags_RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT);
            sys::rtcIntersect1(self.scene, &mut ctx, rh);
        }
        // SAFETY: as above; a null argument pointer selects Embree 4's default arguments.
        #[cfg(embree4)]
        unsafe {
            sys::rtcIntersect1(self.scene, rh, ptr::null_mut());
        }
    }
}

/// Embree's intersection and occlusion filter on masked geometry (the same for both queries):
/// rejects each valid candidate hit of the N-wide packet that [`super::cut_out`] says is cut out,
/// so that Embree traverses on behind it. `RTCRayN` and `RTCHitN` are structures of arrays with
/// stride N, in the same layout in Embree 3 and 4 (`rtcore_ray.h`'s `RTCRayN_*`/`RTCHitN_*`).
unsafe extern "C" fn cut_out_filter(args: *const sys::RTCFilterFunctionNArguments) {
    // SAFETY: Embree passes valid arguments for the duration of the call: `valid` has N entries,
    // `ray` and `hit` N-wide packets; the user pointer is the `&Scene` set in `EmbreeAccel::new`,
    // alive for as long as the Embree scene is.
    let (args, scene) = unsafe {
        let args = &*args;
        (args, &*(args.geometryUserPtr as *const Scene))
    };
    let n = args.N as usize;
    let (ray, hit) = (args.ray as *const f32, args.hit as *const f32);
    for i in 0..n {
        // SAFETY: i < N, inside the valid mask.
        let valid = unsafe { &mut *args.valid.add(i) };
        if *valid == 0 {
            continue;
        }
        // SAFETY: field k of lane i sits at element k·N + i, k < 12 for rays and < 7 for hits.
        let r = |k: usize| unsafe { *ray.add(k * n + i) };
        let h = |k: usize| unsafe { *hit.add(k * n + i) };
        let prim = h(5).to_bits();
        let geom = h(6).to_bits();
        // Our own ray: origin, direction and tnear as we gave them; tfar is the candidate's t now.
        let own = Ray {
            org: Vec3::new(r(0), r(1), r(2)),
            dir: Vec3::new(r(4), r(5), r(6)),
            tnear: r(3),
            tfar: f32::INFINITY,
        };
        if super::cut_out(scene, geom, prim, &own, (h(3), h(4))) {
            *valid = 0;
        }
    }
}

/// The validity mask of a 16-wide packet, aligned as `rtcIntersect16` requires.
#[repr(C, align(64))]
struct Valid16([i32; 16]);

/// Embree's answer for one ray, as its hit structures hold it.
#[derive(Clone, Copy, Default)]
struct Found {
    geom: u32,
    prim: u32,
    t: f32,
    u: f32,
    v: f32,
    /// Embree's unnormalised geometric normal.
    ng: Vec3,
}

impl EmbreeAccel<'_> {
    /// The hit record for Embree's answer to `ray`.
    fn finish(&self, ray: &Ray, f: Found) -> Option<Hit> {
        let mesh = &self.meshes.meshes[f.geom as usize];
        // Our own triangle test gives the answer so both backends agree to the bit; Embree's own
        // numbers stand in on the rare edge where the two tests disagree about a grazing hit.
        refine_hit(mesh, f.geom, f.prim, ray).or_else(|| {
            let [p0, p1, p2] = mesh.triangle(f.prim as usize);
            let own = (p1 - p0).cross(p2 - p0);
            let ng = if own.dot(f.ng) < 0.0 { -f.ng } else { f.ng };
            Some(Hit { t: f.t, geom: f.geom, prim: f.prim, u: f.u, v: f.v, ng: ng.normalize_or_zero() })
        })
    }

    fn packet16(&self, rays: &[Ray], out: &mut [Option<Hit>]) {
        let n = rays.len().min(16);
        let mut valid = Valid16([0; 16]);
        let mut rh = sys::RTCRayHit16::default();
        for (i, r) in rays.iter().take(n).enumerate() {
            debug_assert!(r.is_valid(), "a ray no backend may trace reached Embree: {r:?}");
            valid.0[i] = -1;
            rh.ray.org_x[i] = r.org.x;
            rh.ray.org_y[i] = r.org.y;
            rh.ray.org_z[i] = r.org.z;
            rh.ray.dir_x[i] = r.dir.x;
            rh.ray.dir_y[i] = r.dir.y;
            rh.ray.dir_z[i] = r.dir.z;
            rh.ray.tnear[i] = r.tnear;
            rh.ray.tfar[i] = r.tfar;
            rh.ray.mask[i] = u32::MAX;
            rh.hit.geomID[i] = INVALID_ID;
            rh.hit.primID[i] = INVALID_ID;
            rh.hit.instID[0][i] = INVALID_ID;
        }
        // SAFETY: the scene is committed; `valid` and `rh` have the 64-byte alignment Embree
        // requires (checked by bindgen's layout tests and the repr above) and live for the call.
        #[cfg(embree3)]
        unsafe {
            let mut ctx = Self::context(sys::RTCIntersectContextFlags_RTC_INTERSECT_CONTEXT_FLAG_COHERENT);
            sys::rtcIntersect16(valid.0.as_ptr(), self.scene, &mut ctx, &mut rh);
        }
        // SAFETY: as above, with Embree 4's default arguments.
        #[cfg(embree4)]
        unsafe {
            sys::rtcIntersect16(valid.0.as_ptr(), self.scene, &mut rh, ptr::null_mut());
        }
        for (i, (r, o)) in rays.iter().zip(out.iter_mut()).take(n).enumerate() {
            let (g, p) = (rh.hit.geomID[i], rh.hit.primID[i]);
            *o = if g == INVALID_ID {
                None
            } else {
                let ng = Vec3::new(rh.hit.Ng_x[i], rh.hit.Ng_y[i], rh.hit.Ng_z[i]);
                self.finish(r, Found { geom: g, prim: p, t: rh.ray.tfar[i], u: rh.hit.u[i], v: rh.hit.v[i], ng })
            };
        }
    }
}

impl Accel for EmbreeAccel<'_> {
    fn intersect(&self, ray: &Ray) -> Option<Hit> {
        debug_assert!(ray.is_valid(), "a ray no backend may trace reached Embree: {ray:?}");
        let mut rh = Self::ray_hit(ray);
        self.raw_intersect(&mut rh);
        if rh.hit.geomID == INVALID_ID {
            return None;
        }
        let h = &rh.hit;
        let ng = Vec3::new(h.Ng_x, h.Ng_y, h.Ng_z);
        self.finish(ray, Found { geom: h.geomID, prim: h.primID, t: rh.ray.tfar, u: h.u, v: h.v, ng })
    }

    fn intersect_packet(&self, rays: &[Ray], out: &mut [Option<Hit>]) {
        for (r, o) in rays.chunks(16).zip(out.chunks_mut(16)) {
            self.packet16(r, o);
        }
    }

    fn intersect_batch(&self, rays: &[Ray], out: &mut [Option<Hit>]) {
        // Single-ray traversal: 16-wide incoherent packets (rtcIntersect16) gave 29-32 % of the
        // raw rate against 48-49 % (2 alternating rounds of `embrace bench` on the 1M mesh, 1
        // thread), and rtcOccluded16 for shadow rays no gain (47-51 %), so neither is used.
        // All of a chunk's traversals first, then all of its hit refinements: each refinement
        // reads the hit triangle's indices and vertices from the scene's arrays (cache misses
        // on a large mesh), and apart from the traversals those loads are in flight together.
        const CHUNK: usize = 64;
        let mut raw = [Found::default(); CHUNK];
        for (rs, os) in rays.chunks(CHUNK).zip(out.chunks_mut(CHUNK)) {
            for (r, h) in rs.iter().zip(raw.iter_mut()) {
                debug_assert!(r.is_valid(), "a ray no backend may trace reached Embree: {r:?}");
                let mut rh = Self::ray_hit(r);
                self.raw_intersect(&mut rh);
                let ng = Vec3::new(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
                *h = Found { geom: rh.hit.geomID, prim: rh.hit.primID, t: rh.ray.tfar, u: rh.hit.u, v: rh.hit.v, ng };
            }
            for ((r, h), o) in rs.iter().zip(raw.iter()).zip(os.iter_mut()) {
                *o = if h.geom == INVALID_ID { None } else { self.finish(r, *h) };
            }
        }
    }

    fn has_packets(&self) -> bool {
        true
    }

    fn occluded(&self, ray: &Ray) -> bool {
        debug_assert!(ray.is_valid(), "a ray no backend may trace reached Embree: {ray:?}");
        let mut r = Self::ray_hit(ray).ray;
        // SAFETY: the scene is committed; r is a properly aligned RTCRay owned by this frame.
        #[cfg(embree3)]
        unsafe {
            let mut ctx = Self::context(sys::RTCIntersectContextFlags_RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT);
            sys::rtcOccluded1(self.scene, &mut ctx, &mut r);
        }
        // SAFETY: as above, with Embree 4's default arguments.
        #[cfg(embree4)]
        unsafe {
            sys::rtcOccluded1(self.scene, &mut r, ptr::null_mut());
        }
        // An occluded ray comes back with tfar = −∞.
        r.tfar == f32::NEG_INFINITY
    }

    fn name(&self) -> &'static str {
        "embree"
    }

    fn memory_bytes(&self) -> usize {
        self.bytes
    }

    fn prepare_thread(&self) {
        set_ftz_daz();
    }

    fn version(&self) -> Option<String> {
        version()
    }
}

impl Drop for EmbreeAccel<'_> {
    fn drop(&mut self) {
        // SAFETY: the scene handle was created in new() and is released exactly once.
        unsafe { sys::rtcReleaseScene(self.scene) };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Mesh;

    #[test]
    fn headers_and_library_must_agree_on_major_and_minor() {
        assert!(check_version((3, 13, 5), (3, 13, 5)).is_ok());
        assert!(check_version((4, 3, 3), (4, 3, 1)).is_ok(), "a patch release keeps the layouts");
        for (headers, loaded) in
            [((4, 2, 0), (4, 3, 3)), ((4, 3, 3), (4, 4, 0)), ((3, 13, 5), (4, 3, 3)), ((4, 3, 3), (3, 13, 5))]
        {
            let msg = check_version(headers, loaded).expect_err("must refuse");
            let v = |x: Version| format!("{}.{}.{}", x.0, x.1, x.2);
            assert!(msg.contains(&v(headers)) && msg.contains(&v(loaded)), "{msg}");
            assert!(msg.contains("cargo clean -p embrace && cargo build"), "{msg}");
        }
        // This binary passed the check, so its headers match the library it loaded.
        let loaded = version().expect("device");
        assert!(loaded.starts_with(&format!("{}.{}.", HEADERS.0, HEADERS.1)), "{loaded} against {HEADERS:?}");
    }

    #[test]
    fn error_codes_read_as_sentences() {
        let msg = describe(sys::RTCError::RTC_ERROR_OUT_OF_MEMORY, " allocation failed ");
        assert_eq!(msg, "Embree ran out of memory: allocation failed (RTC_ERROR_OUT_OF_MEMORY)");
        assert!(describe(sys::RTCError::RTC_ERROR_UNKNOWN, "").starts_with("Embree failed ("));
    }

    #[test]
    fn a_mesh_without_the_spare_vertex_is_copied_not_overread() {
        // Built by hand, not by Mesh::new: the allocation ends at the last vertex.
        let mut positions = vec![Vec3::new(-1.0, -1.0, 0.0), Vec3::new(1.0, -1.0, 0.0), Vec3::new(0.0, 1.0, 0.0)];
        positions.shrink_to_fit();
        let mesh = Mesh {
            positions,
            indices: vec![[0, 1, 2]],
            normals: None,
            uvs: None,
            uvs1: None,
            tangents: None,
            material: 0,
        };
        assert!(mesh.padded_positions().is_none());
        assert!(Mesh::new(mesh.positions.clone(), vec![[0, 1, 2]], None, 0).padded_positions().is_some());
        let scene = Scene {
            path: "triangle".into(),
            meshes: vec![mesh],
            materials: Vec::new(),
            textures: Vec::new(),
            cutouts: Vec::new(),
            features: Default::default(),
            cameras: Vec::new(),
            bounds: (Vec3::splat(-1.0), Vec3::ONE),
            environment: None,
            lights: Vec::new(),
            warnings: Vec::new(),
        };
        let accel = EmbreeAccel::new(&scene).expect("build");
        assert!(accel._copies[0].is_some());
        let hit = accel.intersect(&Ray::new(Vec3::new(0.0, 0.0, 2.0), -Vec3::Z)).expect("hit");
        assert_eq!((hit.prim, hit.t), (0, 2.0));
    }
}
