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
