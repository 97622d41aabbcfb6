//! Errors split by who is at fault: bad input (exit 2) or a bug/system failure (exit 1).

use std::path::Path;

/// An error that the CLI turns into an exit code: [`Error::Input`] → 2, [`Error::Internal`] → 1.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad input or arguments; the message names the file (if any) and what is wrong.
    #[error("{0}")]
    Input(String),
    /// Something that is not the user's fault.
    #[error("internal error: {0}")]
    Internal(String),
}

impl Error {
    /// An input error about `path`: "PATH: what".
    pub fn file(path: &Path, what: impl std::fmt::Display) -> Self {
        Error::Input(format!("{}: {}", path.display(), what))
    }
    /// An input error with no file attached.
    pub fn input(what: impl std::fmt::Display) -> Self {
        Error::Input(what.to_string())
    }
    /// An internal error.
    pub fn internal(what: impl std::fmt::Display) -> Self {
        Error::Internal(what.to_string())
    }
    /// The process exit code SPEC section 6 assigns: 2 for input errors, 1 otherwise.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Input(_) => 2,
            Error::Internal(_) => 1,
        }
    }
}

/// Result with [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

thread_local! {
    /// Depth of [`catch_input`] calls on this thread: while > 0, the CLI's panic hook is silent.
    static CATCHING: std::cell::Cell<u32> = const { std::cell::Cell::new(0) };
    /// Where the last caught panic happened (set by the hook), for the error message.
    static LOCATION: std::cell::RefCell<Option<String>> = const { std::cell::RefCell::new(None) };
}

/// Runs `f`, a loader of `path`; a panic inside it — a dependency's bug that malformed input
/// triggers — becomes the input error "PATH: `what`: the panic's message" rather than a crash.
///
/// Loaders only: the code inside must run on this thread (a panic on another thread is not
/// caught here), and must not leave shared state half-updated.
pub fn catch_input<T>(path: &Path, what: &str, f: impl FnOnce() -> Result<T>) -> Result<T> {
    CATCHING.with(|c| c.set(c.get() + 1));
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    CATCHING.with(|c| c.set(c.get() - 1));
    result.unwrap_or_else(|payload| {
        let text = payload
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| payload.downcast_ref::<&str>().copied())
            .unwrap_or("a library failed on this file");
        let text = text.split_whitespace().collect::<Vec<_>>().join(" ");
        let at = LOCATION.with(|l| l.borrow_mut().take()).map(|l| format!(" (at {l})")).unwrap_or_default();
        Err(Error::file(path, format!("{what}: {text}{at}")))
    })
}

/// The CLI's panic hook (SPEC section 6: never exit 101): a panic inside [`catch_input`] prints
/// nothing (it becomes an input error, exit 2); any other prints "embrace: internal error: …" and
/// exits 1 from the hook, before unwinding.
pub fn install_panic_hook() {
    std::panic::set_hook(Box::new(|info| {
        if CATCHING.with(|c| c.get()) > 0 {
            let at = info.location().map(|l| format!("{}:{}", crate_relative(l.file()), l.line()));
            LOCATION.with(|l| *l.borrow_mut() = at);
            return;
        }
        eprintln!("embrace: internal error: {info}");
        std::process::exit(1);
    }));
}

/// "gltf-json-1.4.1/src/mesh.rs" for a file in cargo's registry (no home folder in messages).
fn crate_relative(file: &str) -> &str {
    match file.split_once("/registry/src/") {
        Some((_, rest)) => rest.split_once('/').map_or(rest, |(_, krate)| krate),
        None => file,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn catch_input_turns_a_panic_into_an_input_error_naming_the_file() {
        let path = Path::new("scenes/broken.glb");
        let err =
            catch_input::<()>(path, "invalid glTF", || panic!("index out of bounds:\n the len is 3")).unwrap_err();
        assert!(matches!(err, Error::Input(_)), "{err}");
        // One line: the panic's message with its whitespace runs folded.
        assert_eq!(err.to_string(), "scenes/broken.glb: invalid glTF: index out of bounds: the len is 3");
        let err = catch_input::<()>(path, "invalid glTF", || std::panic::panic_any(7u8)).unwrap_err();
        assert_eq!(err.to_string(), "scenes/broken.glb: invalid glTF: a library failed on this file");
        // The hook is silent only inside: the depth is back to 0 after a panic and nested calls.
        assert_eq!(CATCHING.with(|c| c.get()), 0);
        let inner = catch_input(path, "outer", || catch_input(path, "inner", || -> Result<u8> { panic!("deep") }));
        assert_eq!(inner.unwrap_err().to_string(), "scenes/broken.glb: inner: deep");
        assert_eq!(CATCHING.with(|c| c.get()), 0);
    }

    #[test]
    fn catch_input_passes_results_through() {
        let path = Path::new("x.hdr");
        assert_eq!(catch_input(path, "w", || Ok(5)).unwrap(), 5);
        let err = catch_input::<()>(path, "w", || Err(Error::internal("out of memory"))).unwrap_err();
        assert!(matches!(err, Error::Internal(_)), "{err}");
    }

    #[test]
    fn registry_paths_lose_the_home_folder() {
        let file = "/home/u/.cargo/registry/src/index.crates.io-1949cf8c6b5b557f/gltf-json-1.4.1/src/mesh.rs";
        assert_eq!(crate_relative(file), "gltf-json-1.4.1/src/mesh.rs");
        assert_eq!(crate_relative("src/scene/gltf.rs"), "src/scene/gltf.rs");
    }
}
