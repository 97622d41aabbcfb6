//! `embrace info`: what a scene holds, what lights it, and what it costs in memory.

use std::fmt::Write as _;
use std::path::Path;

use serde_json::json;

use crate::error::{Error, Result};
use crate::film::metadata::read_header;
use crate::film::Format;
use crate::scene::Scene;

use super::emit;

/// `embrace info`: what the scene holds and what it costs in memory, or for an OpenEXR file
/// (by its extension) what its header says embrace made it from.
pub fn info(path: &Path, as_json: bool) -> Result<()> {
    if Format::of(path) == Some(Format::Exr) {
        return image_info(path, as_json);
    }
    let scene = Scene::load(path)?;
    let (lo, hi) = scene.bounds;
    let camera = scene.cameras.first().map(|(name, c)| {
        json!({"name": name, "position": c.position.to_array(), "forward": c.forward.to_array(), "yfov_deg": c.yfov.to_degrees(), "orthographic_ymag": c.ortho})
    });
    let tris = scene.triangle_count();
    let bytes = scene.memory_bytes();
    let emissive = scene.emissive_triangles();
    // What lights the scene where no map is given (SPEC section 3).
    let default_environment = if scene.has_lights() { "black" } else { "uniform radiance 1" };
    let v = json!({
        "file": path.display().to_string(),
        "triangles": tris,
        "meshes": scene.meshes.len(),
        "vertices": scene.meshes.iter().map(|m| m.positions.len()).sum::<usize>(),
        "materials": scene.materials.iter().map(|m| json!({
            "name": m.name, "diffuse": m.rho_d.to_array(), "specular": m.rho_s.to_array(), "exponent": m.exponent,
            "textured": m.base_color_texture.is_some(), "emission": m.emission.to_array(),
            "textures": material_textures(m).iter().map(|(kind, t, used)| json!({
                "kind": kind, "texcoord": t.tex_coord, "transformed": t.transform.is_some(), "used": used}))
                .collect::<Vec<_>>()})).collect::<Vec<_>>(),
        "unmodelled": scene.features.unmodelled,
        "notes": scene.features.notes,
        "bounds": {"min": lo.to_array(), "max": hi.to_array()},
        "camera": camera,
        "cameras": scene.cameras.len(),
        "environment": scene.environment.as_ref().map(|e| e.path.display().to_string()),
        "environment_mapping": scene.environment.as_ref().map(|e| e.mapping.unwrap_or_default().name()),
        "environment_scale": scene.environment.as_ref().map(|e| e.scale.unwrap_or(1.0)),
        "environment_rotate_deg": scene.environment.as_ref().map(|e| e.rotate_deg.unwrap_or(0.0)),
        "lights": {
            "emissive_triangles": emissive.0,
            "emissive_materials": emissive.1,
            "emissive_material_names": emissive_materials(&scene),
            "emissive_zero_area_skipped": scene.emissive_zero_area(),
            "emissive_power": emissive_power(&scene).to_array(),
            "punctual": scene.features.punctual_lights,
            "punctual_modelled": true,
            "punctual_lights": scene.lights.iter().map(punctual_json).collect::<Vec<_>>(),
            "default_environment": default_environment,
        },
        "scene_bytes": bytes,
        "bytes_per_triangle": bytes as f64 / tris.max(1) as f64,
        "warnings": scene.warnings,
    });
    let mut out = String::new();
    if as_json {
        let _ = writeln!(out, "{}", serde_json::to_string_pretty(&v).map_err(Error::internal)?);
        return emit(&out);
    }
    let _ = writeln!(out, "file        {}", path.display());
    let _ = writeln!(out, "triangles   {tris}");
    let _ = writeln!(out, "meshes      {}", scene.meshes.len());
    let _ = writeln!(out, "materials   {}", scene.materials.len());
    for m in &scene.materials {
        let _ = writeln!(
            out,
            "  {:<20} diffuse {:.3?} specular {:.3?} exponent {}{}",
            m.name,
            m.rho_d.to_array(),
            m.rho_s.to_array(),
            m.exponent,
            if m.base_color_texture.is_some() { " (textured)" } else { "" }
        );
        if m.emission != crate::Rgb::ZERO {
            let _ = writeln!(out, "  {:<20} emission {:.3?}", "", m.emission.to_array());
        }
        let textures: Vec<String> = material_textures(m)
            .iter()
            .map(|(kind, t, used)| {
                format!(
                    "{kind} (TEXCOORD_{}{}{})",
                    t.tex_coord,
                    if t.transform.is_some() { ", transformed" } else { "" },
                    if *used { "" } else { ", ignored" }
                )
            })
            .collect();
        if !textures.is_empty() {
            let _ = writeln!(out, "  {:<20} textures: {}", "", textures.join(", "));
        }
    }
    let _ = writeln!(out, "bounds      {:.4?} .. {:.4?}", lo.to_array(), hi.to_array());
    match scene.cameras.first() {
        Some((name, c)) => writeln!(
            out,
            "camera      \"{name}\" at {:.3?} looking {:.3?}, {} ({} in file)",
            c.position.to_array(),
            c.forward.to_array(),
            match c.ortho {
                Some(h) => format!("orthographic, half-height {h}"),
                None => format!("yfov {:.1}°", c.yfov.to_degrees()),
            },
            scene.cameras.len()
        )
        .ok(),
        None => writeln!(
            out,
            "camera      none (the bounds framed from a three-quarter view above, yfov 40°; or --eye/--target)"
        )
        .ok(),
    };
    let _ = match &scene.environment {
        Some(e) => writeln!(
            out,
            "environment {} ({}, scale {}, rotated {}° about +Y; --env overrides it)",
            e.path.display(),
            e.mapping.unwrap_or_default().name(),
            e.scale.unwrap_or(1.0),
            e.rotate_deg.unwrap_or(0.0)
        ),
        None if scene.has_lights() => {
            writeln!(out, "environment none: black, the scene's own lights light it (or --env FILE, --uniform-env)")
        }
        None => writeln!(out, "environment none: the default uniform sky of radiance 1 (or --env FILE)"),
    };
    let mut lights = vec!["the environment".to_string()];
    if emissive.0 > 0 {
        lights.push(format!(
            "{} emissive triangle(s) in {} material(s) ({}), power {:.4?} W",
            emissive.0,
            emissive.1,
            emissive_materials(&scene).join(", "),
            emissive_power(&scene).to_array()
        ));
    }
    if scene.emissive_zero_area() > 0 {
        lights.push(format!("{} zero-area emissive triangle(s) skipped", scene.emissive_zero_area()));
    }
    if !scene.lights.is_empty() {
        lights.push(format!("{} KHR_lights_punctual light(s)", scene.lights.len()));
    }
    let _ = writeln!(out, "lights      {}", lights.join("; "));
    for l in &scene.lights {
        let _ = writeln!(out, "  {}", punctual_text(l));
    }
    let _ = writeln!(out, "memory      {bytes} bytes ({:.1} bytes/triangle)", bytes as f64 / tris.max(1) as f64);
    if !scene.features.unmodelled.is_empty() {
        let _ = writeln!(out, "unmodelled  {}", scene.features.unmodelled.join(", "));
    }
    for w in &scene.warnings {
        let _ = writeln!(out, "warning     {w}");
    }
    for n in &scene.features.notes {
        let _ = writeln!(out, "note        {n}");
    }
    emit(&out)
}

/// The names of the materials that emit and are used by some triangle.
fn emissive_materials(scene: &Scene) -> Vec<String> {
    scene
        .materials
        .iter()
        .enumerate()
        .filter(|(i, m)| m.emission != crate::Rgb::ZERO && scene.meshes.iter().any(|mesh| mesh.material as usize == *i))
        .map(|(_, m)| m.name.clone())
        .collect()
}

/// The emitted power of the emissive triangles, Φ = π Σ A·L (one-sided Lambertian emitters) with L
/// the material's emission factor: an upper bound where an emissive texture darkens it.
fn emissive_power(scene: &Scene) -> crate::Rgb {
    let mut total = glam::DVec3::ZERO;
    for mesh in &scene.meshes {
        let Some(m) = scene.materials.get(mesh.material as usize).filter(|m| m.emission != crate::Rgb::ZERO) else {
            continue;
        };
        let area: f64 = (0..mesh.indices.len())
            .map(|i| {
                let [a, b, c] = mesh.triangle(i).map(|p| p.as_dvec3());
                0.5 * (b - a).cross(c - a).length()
            })
            .sum();
        total += m.emission.as_dvec3() * area;
    }
    (total * std::f64::consts::PI).as_vec3()
}

/// A punctual light's emitted power (W): 4πI for a point, 2πI·((1 − cos inner) + (cos inner −
/// cos outer)/3) for a spot with glTF's t² falloff; None for a directional light (infinite).
fn punctual_power(l: &crate::scene::Punctual) -> Option<crate::Rgb> {
    use crate::scene::Punctual;
    use std::f32::consts::PI;
    match *l {
        Punctual::Point { intensity, .. } => Some(intensity * 4.0 * PI),
        Punctual::Spot { intensity, cos_inner, cos_outer, .. } => {
            Some(intensity * 2.0 * PI * ((1.0 - cos_inner) + (cos_inner - cos_outer) / 3.0))
        }
        Punctual::Directional { .. } => None,
    }
}

/// One punctual light for `info --json`.
fn punctual_json(l: &crate::scene::PunctualLight) -> serde_json::Value {
    let mut v = json!({
        "name": l.name,
        "type": l.light.kind(),
        "position": l.light.position().map(|p| p.to_array()),
        "direction": l.light.direction().map(|d| d.to_array()),
        "power": punctual_power(&l.light).map(|p| p.to_array()),
    });
    match l.light {
        crate::scene::Punctual::Directional { irradiance, .. } => v["irradiance"] = json!(irradiance.to_array()),
        crate::scene::Punctual::Spot { intensity, cos_inner, cos_outer, .. } => {
            v["intensity"] = json!(intensity.to_array());
            v["inner_cone_deg"] = json!(cos_inner.clamp(-1.0, 1.0).acos().to_degrees());
            v["outer_cone_deg"] = json!(cos_outer.clamp(-1.0, 1.0).acos().to_degrees());
        }
        crate::scene::Punctual::Point { intensity, .. } => v["intensity"] = json!(intensity.to_array()),
    }
    v
}

/// One punctual light for `info`'s text.
fn punctual_text(l: &crate::scene::PunctualLight) -> String {
    use crate::scene::Punctual;
    let power = |p: Option<crate::Rgb>| p.map_or(String::new(), |p| format!(", power {:.4?} W", p.to_array()));
    match l.light {
        Punctual::Point { position, intensity } => format!(
            "{:<20} point at {:.3?}, intensity {:.4?} W/sr{}",
            l.name,
            position.to_array(),
            intensity.to_array(),
            power(punctual_power(&l.light))
        ),
        Punctual::Spot { position, direction, intensity, cos_inner, cos_outer } => format!(
            "{:<20} spot at {:.3?} shining {:.3?}, intensity {:.4?} W/sr, cone {:.1}°..{:.1}°{}",
            l.name,
            position.to_array(),
            direction.to_array(),
            intensity.to_array(),
            cos_inner.clamp(-1.0, 1.0).acos().to_degrees(),
            cos_outer.clamp(-1.0, 1.0).acos().to_degrees(),
            power(punctual_power(&l.light))
        ),
        Punctual::Directional { direction, irradiance } => format!(
            "{:<20} directional travelling {:.3?}, irradiance {:.4?} W/m²",
            l.name,
            direction.to_array(),
            irradiance.to_array()
        ),
    }
}

/// A material's textures by kind (baseColor, metallicRoughness, normal, emissive, occlusion) and
/// whether shading reads them (occlusion never; metallicRoughness not under `extras.phong`).
fn material_textures(m: &crate::bsdf::Material) -> Vec<(&'static str, crate::bsdf::TextureRef, bool)> {
    [
        ("baseColor", m.base_color_texture, true),
        ("metallicRoughness", m.metallic_roughness_texture, m.pbr.is_some()),
        ("normal", m.normal_map.map(|n| n.texture), true),
        ("emissive", m.emissive_texture, true),
        ("occlusion", m.occlusion_texture, false),
    ]
    .into_iter()
    .filter_map(|(kind, t, used)| t.map(|t| (kind, t, used)))
    .collect()
}

/// `embrace info IMAGE.exr`: size, channels and the `embrace.*` header attributes, from the
/// header alone (text: one `name  value` line each, sorted).
fn image_info(path: &Path, as_json: bool) -> Result<()> {
    let h = read_header(path)?;
    let attributes = h.metadata.sorted();
    let mut out = String::new();
    if as_json {
        let map: serde_json::Map<String, serde_json::Value> =
            attributes.iter().map(|(n, v)| (n.clone(), v.json())).collect();
        let v = json!({
            "file": path.display().to_string(),
            "width": h.width,
            "height": h.height,
            "channels": h.channels,
            "attributes": map,
        });
        let _ = writeln!(out, "{}", serde_json::to_string_pretty(&v).map_err(Error::internal)?);
        return emit(&out);
    }
    let width = attributes.iter().map(|(n, _)| n.len()).max().unwrap_or(0).max("channels".len());
    let _ = writeln!(out, "{:<width$}  {}", "file", path.display());
    let _ = writeln!(out, "{:<width$}  {}×{}", "size", h.width, h.height);
    let _ = writeln!(out, "{:<width$}  {}", "channels", h.channels.join(", "));
    if attributes.is_empty() {
        let _ = writeln!(out, "no embrace.* attributes: embrace render or merge did not write this file");
    }
    for (name, value) in &attributes {
        let _ = writeln!(out, "{name:<width$}  {value}");
    }
    emit(&out)
}
