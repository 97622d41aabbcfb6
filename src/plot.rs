//! Chart support shared by `embrace compare` and the examples: the label font, loaded at run
//! time from Debian's `fonts-dejavu-core` (or `EMBRACE_FONT`), since nothing is downloaded or
//! embedded in the binary.

use std::sync::OnceLock;

use plotters::style::FontStyle;

use crate::error::{Error, Result};

/// Where Debian's `fonts-dejavu-core` puts DejaVu Sans.
pub const DEFAULT_FONT: &str = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";

/// The font family name charts use once [`load_font`] has registered it.
pub const FAMILY: &str = "sans-serif";

static LOADED: OnceLock<std::result::Result<(), String>> = OnceLock::new();

/// Registers the chart font (`EMBRACE_FONT` or [`DEFAULT_FONT`]) with plotters, once per process;
/// a missing or unusable file is an input error that says how to install or point to one.
pub fn load_font() -> Result<()> {
    let outcome = LOADED.get_or_init(|| {
        let path = std::env::var("EMBRACE_FONT").unwrap_or_else(|_| DEFAULT_FONT.to_string());
        let bytes = std::fs::read(&path).map_err(|e| {
            format!(
                "{path}: cannot read the chart font ({e}); install Debian's fonts-dejavu-core \
                 (apt-get install fonts-dejavu-core) or set EMBRACE_FONT to a TTF file"
            )
        })?;
        // plotters keeps the font for the whole run; leaking one file's bytes (once, guarded by
        // the OnceLock) is the simplest way to give it the 'static lifetime it needs.
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        plotters::style::register_font(FAMILY, FontStyle::Normal, bytes)
            .map_err(|_| format!("{path}: not a usable TrueType font (set EMBRACE_FONT to a TTF file)"))
    });
    outcome.clone().map_err(Error::input)
}

/// Turns a plotters drawing error into an internal error.
pub fn draw_err(e: impl std::fmt::Debug) -> Error {
    Error::internal(format!("drawing a chart: {e:?}"))
}
