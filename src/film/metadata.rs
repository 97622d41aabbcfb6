//! What an image was made from, as `embrace.*` header attributes of its OpenEXR file (SPEC
//! section 8): written by `render` and `merge`, read back by `embrace info IMAGE.exr`.
//!
//! Strings are stored as UTF-8 bytes in EXR text attributes (the format's text is bytes; OpenEXR
//! itself treats them as UTF-8), so a command line or path of any characters survives the trip.

use std::collections::HashMap;
use std::path::Path;

use exr::meta::attribute::{AttributeValue, Text};

use crate::error::{Error, Result};

/// The prefix of every attribute embrace writes.
pub const PREFIX: &str = "embrace.";

/// One attribute's value.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// A string.
    Text(String),
    /// A 32-bit float.
    Float(f32),
    /// Any other EXR attribute type under an `embrace.` name, as exr's debug text (read only).
    Other(String),
}

impl Value {
    /// The value as JSON: a string or a number (a non-finite float as its name).
    pub fn json(&self) -> serde_json::Value {
        match self {
            Value::Text(s) | Value::Other(s) => serde_json::json!(s),
            // Through the f32's shortest decimal, so that 0.1 reads 0.1 rather than 0.100000001….
            Value::Float(f) if f.is_finite() => {
                serde_json::json!(f.to_string().parse::<f64>().unwrap_or(f64::from(*f)))
            }
            Value::Float(f) => serde_json::json!(f.to_string()),
        }
    }
}

impl std::fmt::Display for Value {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Value::Text(s) | Value::Other(s) => f.write_str(s),
            Value::Float(v) => write!(f, "{v}"),
        }
    }
}

/// `embrace.*` attributes by full name, in the order they were added (names unique).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Metadata(pub Vec<(String, Value)>);

impl Metadata {
    /// Adds (or replaces) the string attribute `embrace.NAME`.
    pub fn text(mut self, name: &str, value: impl Into<String>) -> Self {
        self.set(name, Value::Text(value.into()));
        self
    }

    /// Adds (or replaces) the float attribute `embrace.NAME`.
    pub fn float(mut self, name: &str, value: f64) -> Self {
        self.set(name, Value::Float(value as f32));
        self
    }

    fn set(&mut self, name: &str, value: Value) {
        let full = format!("{PREFIX}{name}");
        match self.0.iter_mut().find(|(n, _)| *n == full) {
            Some(slot) => slot.1 = value,
            None => self.0.push((full, value)),
        }
    }

    /// The value of `name` (the full name, `embrace.` included).
    pub fn get(&self, name: &str) -> Option<&Value> {
        self.0.iter().find(|(n, _)| n == name).map(|(_, v)| v)
    }

    /// The attributes sorted by name.
    pub fn sorted(&self) -> Vec<(String, Value)> {
        let mut v = self.0.clone();
        v.sort_by(|a, b| a.0.cmp(&b.0));
        v
    }

    /// The attributes as exr's custom header attributes.
    pub fn to_exr(&self) -> HashMap<Text, AttributeValue> {
        let text = |s: &str| Text::from_slice_unchecked(s.as_bytes());
        self.0
            .iter()
            .map(|(name, value)| {
                let v = match value {
                    Value::Text(s) | Value::Other(s) => AttributeValue::Text(text(s)),
                    Value::Float(f) => AttributeValue::F32(*f),
                };
                (text(name), v)
            })
            .collect()
    }

    /// The `embrace.*` attributes among exr's header attributes.
    fn from_exr<'a>(attributes: impl Iterator<Item = (&'a Text, &'a AttributeValue)>) -> Metadata {
        let mut out: Vec<(String, Value)> = attributes
            .filter(|(name, _)| name.bytes().starts_with(PREFIX.as_bytes()))
            .map(|(name, value)| {
                let v = match value {
                    AttributeValue::Text(t) => Value::Text(String::from_utf8_lossy(t.bytes()).into_owned()),
                    AttributeValue::F32(f) => Value::Float(*f),
                    other => Value::Other(format!("{other:?}")),
                };
                (String::from_utf8_lossy(name.bytes()).into_owned(), v)
            })
            .collect();
        out.sort_by(|a, b| a.0.cmp(&b.0));
        out.dedup_by(|a, b| a.0 == b.0);
        Metadata(out)
    }
}

/// What an OpenEXR file's header says: its size, its channels and its `embrace.*` attributes.
#[derive(Clone, Debug, PartialEq)]
pub struct ExrHeader {
    /// Width of the first part in pixels.
    pub width: usize,
    /// Height of the first part in pixels.
    pub height: usize,
    /// Every part's channel names, each prefixed by its part's layer name where it has one.
    pub channels: Vec<String>,
    /// The `embrace.*` attributes (of every part), sorted by name.
    pub metadata: Metadata,
}

/// Reads only the header of an OpenEXR file (an input error naming it when it is none).
pub fn read_header(path: &Path) -> Result<ExrHeader> {
    let meta = exr::meta::MetaData::read_from_file(path, false)
        .map_err(|e| Error::file(path, format!("cannot read the OpenEXR header: {e}")))?;
    let first = meta.headers.first().ok_or_else(|| Error::file(path, "an OpenEXR file with no header"))?;
    let mut channels = Vec::new();
    for h in &meta.headers {
        let layer = h.own_attributes.layer_name.as_ref().map(|n| String::from_utf8_lossy(n.bytes()).into_owned());
        for c in &h.channels.list {
            let name = String::from_utf8_lossy(c.name.bytes()).into_owned();
            channels.push(match &layer {
                Some(l) => format!("{l}.{name}"),
                None => name,
            });
        }
    }
    let metadata = Metadata::from_exr(
        meta.headers.iter().flat_map(|h| h.own_attributes.other.iter().chain(h.shared_attributes.other.iter())),
    );
    Ok(ExrHeader { width: first.layer_size.width(), height: first.layer_size.height(), channels, metadata })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Rgb;

    #[test]
    fn attributes_survive_a_write_and_a_read() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("a.exr");
        let m = Metadata::default()
            .text("command", "embrace render 'späte Szene ☀.glb'")
            .float("spp", 64.0)
            .text("seed", "7")
            .float("spp", 65.0);
        super::super::output::write_exr_with(&p, 3, 2, &[Rgb::splat(0.5); 6], &m).expect("write");
        let h = read_header(&p).expect("read");
        assert_eq!((h.width, h.height), (3, 2));
        assert_eq!(h.channels, ["B", "G", "R"]);
        assert_eq!(h.metadata, Metadata(m.sorted()));
        assert_eq!(h.metadata.get("embrace.spp"), Some(&Value::Float(65.0)), "set twice: the last one");
        assert_eq!(h.metadata.get("embrace.command"), Some(&Value::Text("embrace render 'späte Szene ☀.glb'".into())));
    }

    #[test]
    fn a_file_that_is_no_exr_is_an_input_error_naming_it() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("broken.exr");
        std::fs::write(&p, b"v/1\x01 not an image").expect("write");
        let e = read_header(&p).expect_err("broken");
        assert_eq!(e.exit_code(), 2);
        assert!(e.to_string().contains("broken.exr"), "{e}");
    }
}
