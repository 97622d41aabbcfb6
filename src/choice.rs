//! Options that pick one of a few named values: strategy, MIS heuristic, sampler, mapping and
//! backend. Each is a `clap::ValueEnum`, whose variants are the one list of their names; these
//! helpers give a value's name and parse one from a file or a `--methods` item with a message
//! that lists the valid names.

use clap::ValueEnum;

use crate::error::{Error, Result};

/// The command-line name of `value`.
pub fn name<T: ValueEnum>(value: &T) -> String {
    value.to_possible_value().map(|p| p.get_name().to_string()).unwrap_or_default()
}

/// Every name of `T`, for messages: "a, b or c".
pub fn names<T: ValueEnum>() -> String {
    let all: Vec<String> = T::value_variants().iter().map(name).collect();
    match all.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
        _ => all.join(""),
    }
}

/// The value named `text` (trimmed, case-insensitive); the error names `what` and the valid names.
pub fn parse<T: ValueEnum>(what: &str, text: &str) -> Result<T> {
    T::from_str(text.trim(), true)
        .map_err(|_| Error::input(format!("unknown {what} '{text}' (expected {})", names::<T>())))
}

/// `name()`, `Display` and `FromStr` (see [`parse`]) for a `ValueEnum` choice.
macro_rules! named_choice {
    ($t:ty, $what:literal) => {
        impl $t {
            /// The command-line name.
            pub fn name(self) -> String {
                $crate::choice::name(&self)
            }
        }
        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(&$crate::choice::name(self))
            }
        }
        impl std::str::FromStr for $t {
            type Err = $crate::error::Error;
            fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
                $crate::choice::parse($what, s)
            }
        }
    };
}
pub(crate) use named_choice;

/// A choice the user names, or leaves to embrace (`auto`: decided from pilot renders).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Pick<T> {
    /// This value.
    Fixed(T),
    /// Chosen by pilot renders ([`crate::auto`]).
    Auto,
}

impl<T: Copy> Pick<T> {
    /// The fixed value, or `otherwise` for `auto`.
    pub fn or(self, otherwise: T) -> T {
        match self {
            Pick::Fixed(v) => v,
            Pick::Auto => otherwise,
        }
    }

    /// True for `auto`.
    pub fn is_auto(self) -> bool {
        matches!(self, Pick::Auto)
    }
}

impl<T: Default> Default for Pick<T> {
    fn default() -> Self {
        Pick::Fixed(T::default())
    }
}

impl<T: ValueEnum> std::fmt::Display for Pick<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Pick::Fixed(v) => f.write_str(&name(v)),
            Pick::Auto => f.write_str("auto"),
        }
    }
}

/// `auto`, or one of `T`'s names; the error lists them all.
pub fn parse_pick<T: ValueEnum>(what: &str, text: &str) -> Result<Pick<T>> {
    if text.trim().eq_ignore_ascii_case("auto") {
        return Ok(Pick::Auto);
    }
    T::from_str(text.trim(), true).map(Pick::Fixed).map_err(|_| {
        let all: Vec<String> = T::value_variants().iter().map(name).collect();
        Error::input(format!("unknown {what} '{text}' (expected {} or auto)", all.join(", ")))
    })
}
