//! `KHR_lights_punctual`: the lights a file defines, checked from the raw JSON before the gltf
//! crate sees them (its accessors unwrap the type and the spot parameters, and its validation
//! would name a bad light only by a JSON path), then placed by the nodes that carry them.
//!
//! Units (SPEC section 4, Lights): `color × intensity` is a point or spot light's radiant
//! intensity (W/sr) and a directional light's irradiance on a surface facing it (W/m²), in the
//! map's radiance units; `range` is ignored (named once in a warning).

use std::f32::consts::FRAC_PI_2;
use std::path::Path;

use glam::{Mat3, Mat4, Vec3};
use gltf::json::extensions::scene::khr_lights_punctual::{Light, Type};
use gltf::json::validation::Checked;

use crate::error::{Error, Result};
use crate::scene::{Punctual, PunctualLight, MAX_COORDINATE};
use crate::Rgb;

/// The lights the file defines (an empty slice without the extension).
fn defined(json: &gltf::json::Root) -> &[Light] {
    json.extensions.as_ref().and_then(|e| e.khr_lights_punctual.as_ref()).map_or(&[], |l| &l.lights[..])
}

/// "KHR_lights_punctual light N" or "… light N \"name\"", for messages.
fn label(index: usize, light: &Light) -> String {
    match &light.name {
        Some(n) => format!("KHR_lights_punctual light {index} \"{n}\""),
        None => format!("KHR_lights_punctual light {index}"),
    }
}

/// The light index each node carries (None where it carries none), one entry per node.
pub(super) fn of_nodes(json: &gltf::json::Root) -> Vec<Option<usize>> {
    json.nodes
        .iter()
        .map(|n| n.extensions.as_ref().and_then(|e| e.khr_lights_punctual.as_ref()).map(|l| l.light.value()))
        .collect()
}

/// Refuses a light that cannot be rendered as the file means it: an unknown type, a spot without
/// its cone, a negative or non-finite colour or intensity, cone angles outside
/// 0 ≤ inner ≤ outer ≤ π/2 (outer > 0), and a node naming a light the file does not define.
pub(super) fn check(path: &Path, json: &gltf::json::Root) -> Result<()> {
    let lights = defined(json);
    for (i, light) in lights.iter().enumerate() {
        let fail = |what: String| Err(Error::file(path, format!("{}: {what}", label(i, light))));
        let kind = match &light.type_ {
            Checked::Valid(t) => *t,
            Checked::Invalid => return fail("unknown light type (expected point, spot or directional)".into()),
        };
        if !light.intensity.is_finite() || light.intensity < 0.0 {
            return fail(format!("intensity {} must be a finite number ≥ 0", light.intensity));
        }
        if !light.color.iter().all(|c| c.is_finite() && *c >= 0.0) {
            return fail(format!("color {:?} must be finite and ≥ 0 in every channel", light.color));
        }
        match (kind, &light.spot) {
            (Type::Spot, None) => return fail("a spot light without its \"spot\" cone".into()),
            (Type::Spot, Some(s)) => {
                let (inner, outer) = (s.inner_cone_angle, s.outer_cone_angle);
                if !(inner.is_finite() && inner >= 0.0) {
                    return fail(format!("innerConeAngle {inner} must be finite and ≥ 0"));
                }
                if !(outer.is_finite() && outer > 0.0 && outer >= inner && outer <= FRAC_PI_2) {
                    return fail(format!(
                        "outerConeAngle {outer} must be in [innerConeAngle, π/2] = [{inner}, {FRAC_PI_2}] and > 0"
                    ));
                }
            }
            _ => {}
        }
    }
    for (n, light) in of_nodes(json).into_iter().enumerate() {
        if let Some(l) = light.filter(|l| *l >= lights.len()) {
            return Err(Error::file(
                path,
                format!("node {n}: names KHR_lights_punctual light {l}, but the file defines {}", lights.len()),
            ));
        }
    }
    Ok(())
}

/// A node of the default scene that carries a light: the light's index, the node's world matrix
/// and its name for messages.
pub(super) struct LightNode {
    pub(super) light: usize,
    pub(super) world: Mat4,
    pub(super) node: String,
}

/// The lights the nodes place, in world space, and the warning about `range` where a placed
/// light has one. Refuses a light on a node whose transform is not finite or not invertible
/// (it would have no direction), or that places it beyond ±[`MAX_COORDINATE`].
pub(super) fn place(
    path: &Path,
    json: &gltf::json::Root,
    nodes: &[LightNode],
) -> Result<(Vec<PunctualLight>, Option<String>)> {
    let lights = defined(json);
    let mut out = Vec::with_capacity(nodes.len());
    let mut ranged = 0;
    for at in nodes {
        let Some(light) = lights.get(at.light) else {
            // `check` refused it already; stay an input error rather than index out of bounds.
            return Err(Error::file(
                path,
                format!("{}: names a KHR_lights_punctual light that is not defined", at.node),
            ));
        };
        let name = light.name.clone().unwrap_or_else(|| format!("light {}", at.light));
        let fail = |what: String| Err(Error::file(path, format!("{} on {}: {what}", label(at.light, light), at.node)));
        let det = Mat3::from_mat4(at.world).determinant();
        if !at.world.is_finite() || !det.is_normal() {
            return fail(
                "the node's transform is not finite and invertible (a zero scale?), so the light has no frame".into(),
            );
        }
        let position = at.world.transform_point3(Vec3::ZERO);
        let aim = at.world.transform_vector3(Vec3::NEG_Z);
        let direction = aim.normalize_or_zero();
        if direction == Vec3::ZERO || !direction.is_finite() {
            return fail(format!("the node's transform maps −Z to {aim}, which has no direction"));
        }
        if position.abs().max_element() > MAX_COORDINATE {
            return fail(format!("position {position} is beyond ±{MAX_COORDINATE:e}"));
        }
        let strength = Rgb::from(light.color) * light.intensity;
        if !strength.is_finite() {
            return fail(format!("color × intensity = {strength} is not finite"));
        }
        ranged += usize::from(light.range.is_some());
        let placed = match (&light.type_, &light.spot) {
            (Checked::Valid(Type::Point), _) => Punctual::Point { position, intensity: strength },
            (Checked::Valid(Type::Directional), _) => Punctual::Directional { direction, irradiance: strength },
            (Checked::Valid(Type::Spot), Some(s)) => Punctual::Spot {
                position,
                direction,
                intensity: strength,
                cos_inner: s.inner_cone_angle.cos(),
                cos_outer: s.outer_cone_angle.cos(),
            },
            _ => return fail("not a point, spot or directional light".into()),
        };
        out.push(PunctualLight { name, light: placed });
    }
    let warning = (ranged > 0).then(|| {
        format!(
            "KHR_lights_punctual range is ignored ({ranged} light(s) have one): lights fall off as 1/r² without a cutoff"
        )
    });
    Ok((out, warning))
}
