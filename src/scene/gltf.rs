//! glTF 2.0 loading (`.gltf` with external or `data:` buffers, and `.glb`).

use std::path::Path;

use glam::{Mat3, Mat4, Vec2, Vec3};
use gltf::mesh::Mode;
use serde::Deserialize;

use super::{Camera, EnvironmentRef, Mesh, Scene};
use crate::bsdf::texture::{Texture, Wrap};
use crate::bsdf::{Material, TextureRef};
use crate::error::{Error, Result};

/// Extensions whose absence would change what the file means; we implement none of them, so a
/// file that *requires* any is refused rather than rendered wrongly.
const SUPPORTED_REQUIRED: &[&str] = &[];

/// Deeper node hierarchies than this are treated as malformed (guards against cycles).
const MAX_DEPTH: usize = 256;

#[derive(Deserialize)]
struct PhongExtras {
    diffuse: Option<[f32; 3]>,
    specular: Option<[f32; 3]>,
    exponent: Option<f32>,
}

#[derive(Deserialize)]
struct MaterialExtras {
    phong: Option<PhongExtras>,
}

#[derive(Deserialize)]
struct EnvironmentExtras {
    uri: String,
    mapping: Option<String>,
    scale: Option<f32>,
    rotate_deg: Option<f32>,
}

#[derive(Deserialize)]
struct RootExtras {
    environment: Option<EnvironmentExtras>,
}

pub(super) fn load(path: &Path) -> Result<Scene> {
    let (doc, buffers, images) = gltf::import(path).map_err(|e| Error::file(path, describe(&e)))?;

    let unsupported: Vec<&str> = doc.extensions_required().filter(|e| !SUPPORTED_REQUIRED.contains(e)).collect();
    if !unsupported.is_empty() {
        return Err(Error::file(path, format!("requires unsupported glTF extension(s): {}", unsupported.join(", "))));
    }

    let mut warnings = Vec::new();
    let mut materials = Vec::with_capacity(doc.materials().len() + 1);
    for (i, m) in doc.materials().enumerate() {
        let name = m.name().map(str::to_owned).unwrap_or_else(|| format!("material {i}"));
        let (mat, warn) = material(path, &name, &m)?;
        if let Some(w) = warn {
            warnings.push(w);
        }
        materials.push(mat);
    }
    let default_material = materials.len() as u32;
    let mut uses_default = false;

    let gscene =
        doc.default_scene().or_else(|| doc.scenes().next()).ok_or_else(|| Error::file(path, "has no scene"))?;

    let mut meshes = Vec::new();
    let mut cameras = Vec::new();
    let mut stack: Vec<(gltf::Node, Mat4, usize)> = gscene.nodes().map(|n| (n, Mat4::IDENTITY, 0)).collect();
    stack.reverse();
    while let Some((node, parent, depth)) = stack.pop() {
        if depth > MAX_DEPTH {
            return Err(Error::file(path, "node hierarchy is deeper than 256 levels (a cycle?)"));
        }
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        if !world.is_finite() {
            return Err(Error::file(path, format!("node {} has a non-finite transform", node.index())));
        }
        if let Some(cam) = node.camera() {
            if let gltf::camera::Projection::Perspective(p) = cam.projection() {
                let name =
                    node.name().or(cam.name()).map(str::to_owned).unwrap_or_else(|| format!("node {}", node.index()));
                cameras.push((name, Camera::from_world(&world, p.yfov())));
            }
        }
        if let Some(mesh) = node.mesh() {
            for prim in mesh.primitives() {
                let material_index = prim.material().index().map(|i| i as u32).unwrap_or_else(|| {
                    uses_default = true;
                    default_material
                });
                let needs_uv = materials
                    .get(material_index as usize)
                    .and_then(|m: &Material| m.base_color_texture)
                    .map(|t| t.tex_coord);
                meshes.push(primitive(path, &mesh, &prim, &buffers, &world, material_index, needs_uv)?);
            }
        }
        let children: Vec<_> = node.children().collect();
        for c in children.into_iter().rev() {
            stack.push((c, world, depth + 1));
        }
    }
    if uses_default {
        // glTF 2.0 §3.9.6: the default material is baseColor 1, metallic 1, roughness 1.
        let (m, _) = Material::from_metallic_roughness("default", [1.0; 4], 1.0, 1.0)?;
        materials.push(m);
    }

    let triangles: usize = meshes.iter().map(|m| m.indices.len()).sum();
    if triangles == 0 {
        return Err(Error::file(path, "contains no triangles in its default scene"));
    }
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    for m in &meshes {
        for p in &m.positions {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
    }

    // Decode only the textures some material samples; their indices are renumbered densely.
    let mut textures = Vec::new();
    let mut remap = std::collections::HashMap::new();
    for m in materials.iter_mut() {
        if let Some(t) = m.base_color_texture.as_mut() {
            let next = remap.len();
            let slot = *remap.entry(t.index).or_insert(next);
            if slot == textures.len() {
                textures.push(texture(path, &doc, &images, t.index)?);
            }
            t.index = slot;
        }
    }
    let environment = root_environment(path, &doc)?;
    Ok(Scene {
        path: path.to_path_buf(),
        meshes,
        materials,
        textures,
        cameras,
        bounds: (lo, hi),
        environment,
        warnings,
    })
}

fn describe(e: &gltf::Error) -> String {
    match e {
        gltf::Error::Io(io) => format!("cannot read: {io}"),
        gltf::Error::Deserialize(d) => format!("not a valid glTF file: {d}"),
        gltf::Error::Validation(v) => {
            let list: Vec<String> = v.iter().take(3).map(|(p, err)| format!("{}: {err}", p.as_str())).collect();
            format!("invalid glTF: {}", list.join("; "))
        }
        other => format!("cannot load glTF: {other}"),
    }
}

fn material(path: &Path, name: &str, m: &gltf::Material) -> Result<(Material, Option<String>)> {
    let extras: Option<MaterialExtras> = match m.extras() {
        Some(raw) => serde_json::from_str(raw.get())
            .map_err(|e| Error::file(path, format!("material \"{name}\": malformed extras: {e}")))?,
        None => None,
    };
    let pbr = m.pbr_metallic_roughness();
    let base = pbr.base_color_factor();
    let (mut mat, warn) = match extras.and_then(|x| x.phong) {
        Some(ph) => Material::from_phong_extras(
            name,
            ph.diffuse.unwrap_or([0.0; 3]),
            ph.specular.unwrap_or([0.0; 3]),
            ph.exponent.unwrap_or(0.0),
        )
        .map_err(|e| Error::file(path, e))?,
        None => Material::from_metallic_roughness(name, base, pbr.metallic_factor(), pbr.roughness_factor())
            .map_err(|e| Error::file(path, e))?,
    };
    if let Some(info) = pbr.base_color_texture() {
        mat.base_color_texture = Some(TextureRef { index: info.texture().index(), tex_coord: info.tex_coord() });
    }
    Ok((mat, warn))
}

fn texture(path: &Path, doc: &gltf::Document, images: &[gltf::image::Data], index: usize) -> Result<Texture> {
    use gltf::image::Format;
    use gltf::texture::WrappingMode;
    let tex = doc.textures().nth(index).ok_or_else(|| Error::file(path, format!("texture {index} does not exist")))?;
    let img = images
        .get(tex.source().index())
        .ok_or_else(|| Error::file(path, format!("texture {index}: image {} missing", tex.source().index())))?;
    let wrap = |m: WrappingMode| match m {
        WrappingMode::ClampToEdge => Wrap::ClampToEdge,
        WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,
        WrappingMode::Repeat => Wrap::Repeat,
    };
    let (ws, wt) = (wrap(tex.sampler().wrap_s()), wrap(tex.sampler().wrap_t()));
    let channels8 = match img.format {
        Format::R8 => Some(1),
        Format::R8G8 => Some(2),
        Format::R8G8B8 => Some(3),
        Format::R8G8B8A8 => Some(4),
        _ => None,
    };
    let channels16 = match img.format {
        Format::R16 => Some(1),
        Format::R16G16 => Some(2),
        Format::R16G16B16 => Some(3),
        Format::R16G16B16A16 => Some(4),
        _ => None,
    };
    let what = |e| Error::file(path, format!("texture {index}: {e}"));
    if let Some(c) = channels8 {
        return Texture::from_rgba8(img.width, img.height, &img.pixels, c, ws, wt).map_err(what);
    }
    if let Some(c) = channels16 {
        let words: Vec<u16> = img.pixels.chunks_exact(2).map(|b| u16::from_le_bytes([b[0], b[1]])).collect();
        return Texture::from_rgba16(img.width, img.height, &words, c, ws, wt).map_err(what);
    }
    Err(Error::file(path, format!("texture {index}: pixel format {:?} is not supported", img.format)))
}

fn primitive(
    path: &Path,
    mesh: &gltf::Mesh,
    prim: &gltf::Primitive,
    buffers: &[gltf::buffer::Data],
    world: &Mat4,
    material: u32,
    uv_set: Option<u32>,
) -> Result<Mesh> {
    let what = || {
        format!(
            "mesh {} primitive {}",
            mesh.name().map_or_else(|| mesh.index().to_string(), |n| format!("\"{n}\"")),
            prim.index()
        )
    };
    if prim.mode() != Mode::Triangles {
        return Err(Error::file(
            path,
            format!("{}: primitive mode {:?} is not supported (only TRIANGLES)", what(), prim.mode()),
        ));
    }
    let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
    let positions: Vec<Vec3> = reader
        .read_positions()
        .ok_or_else(|| Error::file(path, format!("{}: has no POSITION attribute", what())))?
        .map(|p| world.transform_point3(Vec3::from(p)))
        .collect();
    if positions.iter().any(|p| !p.is_finite()) {
        return Err(Error::file(path, format!("{}: non-finite vertex positions", what())));
    }
    let n = positions.len();
    let flat: Vec<u32> = match reader.read_indices() {
        Some(ix) => ix.into_u32().collect(),
        None => (0..n as u32).collect(),
    };
    if !flat.len().is_multiple_of(3) {
        return Err(Error::file(path, format!("{}: {} indices is not a multiple of 3", what(), flat.len())));
    }
    if let Some(bad) = flat.iter().find(|&&i| i as usize >= n) {
        return Err(Error::file(path, format!("{}: index {bad} is out of range ({n} vertices)", what())));
    }
    // A mirroring transform turns counter-clockwise faces clockwise: swap two corners so that the
    // geometric normal keeps pointing outward, as the glTF spec asks.
    let mirrored = Mat3::from_mat4(*world).determinant() < 0.0;
    let indices: Vec<[u32; 3]> =
        flat.chunks_exact(3).map(|c| if mirrored { [c[0], c[2], c[1]] } else { [c[0], c[1], c[2]] }).collect();
    let normal_matrix = Mat3::from_mat4(*world).inverse().transpose();
    let normals = match reader.read_normals() {
        Some(it) => {
            let v: Vec<Vec3> = it.map(|q| (normal_matrix * Vec3::from(q)).normalize_or_zero()).collect();
            if v.len() != n {
                return Err(Error::file(path, format!("{}: {} normals for {n} positions", what(), v.len())));
            }
            Some(v)
        }
        None => None,
    };
    let mut out = Mesh::new(positions, indices, normals, material);
    if let Some(set) = uv_set {
        let uvs: Vec<Vec2> = reader
            .read_tex_coords(set)
            .ok_or_else(|| Error::file(path, format!("{}: material needs TEXCOORD_{set}, which is missing", what())))?
            .into_f32()
            .map(Vec2::from)
            .collect();
        if uvs.len() != n {
            return Err(Error::file(path, format!("{}: {} texture coordinates for {n} positions", what(), uvs.len())));
        }
        out.uvs = Some(uvs);
    }
    Ok(out)
}

fn root_environment(path: &Path, doc: &gltf::Document) -> Result<Option<EnvironmentRef>> {
    let Some(raw) = doc.as_json().extras.as_ref() else {
        return Ok(None);
    };
    let root: RootExtras =
        serde_json::from_str(raw.get()).map_err(|e| Error::file(path, format!("malformed root extras: {e}")))?;
    let Some(e) = root.environment else {
        return Ok(None);
    };
    if e.scale.is_some_and(|s| !s.is_finite() || s < 0.0) {
        return Err(Error::file(path, "extras.environment.scale must be a finite number ≥ 0"));
    }
    if e.rotate_deg.is_some_and(|r| !r.is_finite()) {
        return Err(Error::file(path, "extras.environment.rotate_deg must be finite"));
    }
    Ok(Some(EnvironmentRef {
        path: path.parent().unwrap_or(Path::new(".")).join(e.uri),
        mapping: e.mapping.map(|m| m.parse()).transpose().map_err(|err: Error| Error::file(path, err))?,
        scale: e.scale,
        rotate_deg: e.rotate_deg,
    }))
}
