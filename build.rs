//! Binds the Embree that the system installed (bindgen over `wrapper.h`), when feature `embree` is on.
//!
//! Search order: `EMBREE_DIR` (with `include/` and `lib/`), then the system's `embree4/rtcore.h`,
//! then `embree3/rtcore.h`. Emits `cfg(embree4)` or `cfg(embree3)` for the API generation found.
//!
//! With feature `denoise`, finds Intel Open Image Denoise (the `oidn` crate links it) and records
//! an rpath to it, so that binaries and tests run without LD_LIBRARY_PATH.

fn main() {
    println!("cargo::rustc-check-cfg=cfg(embree3)");
    println!("cargo::rustc-check-cfg=cfg(embree4)");
    #[cfg(feature = "embree")]
    embree::bind();
    #[cfg(feature = "denoise")]
    denoise::locate();
}

#[cfg(feature = "denoise")]
mod denoise {
    use std::env;
    use std::path::{Path, PathBuf};

    const SYSTEM_LIBS: &[&str] = &["/usr/lib/x86_64-linux-gnu", "/usr/lib64", "/usr/lib", "/usr/local/lib"];

    /// The library's real file in `dir` (links resolved), when there is one.
    fn library(dir: &Path) -> Option<PathBuf> {
        dir.join("libOpenImageDenoise.so").canonicalize().ok()
    }

    /// "2.5.1" from ".../libOpenImageDenoise.so.2.5.1".
    fn version(lib: &Path) -> Option<String> {
        let name = lib.file_name()?.to_str()?;
        Some(name.strip_prefix("libOpenImageDenoise.so.")?.to_string()).filter(|v| v.contains('.'))
    }

    pub fn locate() {
        // .cargo/config.toml sets OIDN_DIR to target/oidn (absolute) when the user set none; the
        // `oidn` crate's build script links with OIDN_DIR/lib, this one adds the rpath.
        println!("cargo::rerun-if-env-changed=OIDN_DIR");
        let dir = env::var_os("OIDN_DIR").filter(|d| !d.is_empty()).map(PathBuf::from);
        if let Some(dir) = &dir {
            if dir.is_relative() {
                eprintln!("embrace: OIDN_DIR={} must be an absolute path", dir.display());
                std::process::exit(1);
            }
            let lib_dir = dir.join("lib");
            println!("cargo::rerun-if-changed={}", lib_dir.display());
            if let (Some(lib), Ok(lib_dir)) = (library(&lib_dir), lib_dir.canonicalize()) {
                println!("cargo::rustc-link-arg=-Wl,-rpath,{}", lib_dir.display());
                if let Some(v) = version(&lib) {
                    println!("cargo::rustc-env=EMBRACE_OIDN_VERSION={v}");
                }
                return;
            }
        }
        // A distribution's package with its development link, in the linker's default path.
        if let Some(lib) = SYSTEM_LIBS.iter().find_map(|d| library(Path::new(d))) {
            if let Some(v) = version(&lib) {
                println!("cargo::rustc-env=EMBRACE_OIDN_VERSION={v}");
            }
            return;
        }
        eprintln!(
            "embrace: the cargo feature `denoise` needs Intel Open Image Denoise 2, which was not found\n\
             (looked for lib/libOpenImageDenoise.so in OIDN_DIR={}, then in {}).\n\
             Run scripts/setup.sh (it fetches the library into target/oidn), or set OIDN_DIR to an unpacked\n\
             OIDN 2 release (github.com/OpenImageDenoise/oidn/releases), or build without `--features denoise`.",
            dir.as_deref().map_or("(unset)".into(), |d| d.display().to_string()),
            SYSTEM_LIBS.join(", ")
        );
        std::process::exit(1);
    }
}

#[cfg(feature = "embree")]
mod embree {
    use std::env;
    use std::path::{Path, PathBuf};

    struct Found {
        generation: u32,
        include: Option<PathBuf>,
        lib: Option<PathBuf>,
    }

    const SYSTEM_INCLUDES: &[&str] = &["/usr/include", "/usr/local/include", "/opt/homebrew/include"];

    fn header(dir: &Path, generation: u32) -> bool {
        dir.join(format!("embree{generation}/rtcore.h")).is_file()
    }

    fn find() -> Option<Found> {
        println!("cargo::rerun-if-env-changed=EMBREE_DIR");
        if let Some(dir) = env::var_os("EMBREE_DIR").map(PathBuf::from) {
            let include = dir.join("include");
            for generation in [4, 3] {
                if header(&include, generation) {
                    return Some(Found { generation, include: Some(include), lib: Some(dir.join("lib")) });
                }
            }
            println!("cargo::warning=EMBREE_DIR={} has no include/embree4/rtcore.h or include/embree3/rtcore.h; trying the system", dir.display());
        }
        for generation in [4, 3] {
            // pkg-config knows non-standard prefixes; the plain include directories cover Debian,
            // whose libembree-dev ships no .pc file.
            if let Ok(lib) = pkg_config::Config::new().cargo_metadata(false).probe(&format!("embree{generation}")) {
                if let Some(inc) = lib.include_paths.iter().find(|p| header(p, generation)) {
                    return Some(Found {
                        generation,
                        include: Some(inc.clone()),
                        lib: lib.link_paths.first().cloned(),
                    });
                }
            }
            if SYSTEM_INCLUDES.iter().any(|d| header(Path::new(d), generation)) {
                return Some(Found { generation, include: None, lib: None });
            }
        }
        None
    }

    pub fn bind() {
        println!("cargo::rerun-if-changed=wrapper.h");
        let Some(found) = find() else {
            eprintln!(
                "embrace: Intel Embree was not found (looked in EMBREE_DIR, then for embree4/rtcore.h and embree3/rtcore.h).\n\
                 Install it with `sudo apt-get install libembree-dev libclang-dev pkg-config` (Debian/Ubuntu),\n\
                 or build the pure-Rust backend instead: `cargo build --no-default-features --features obvhs`."
            );
            std::process::exit(1);
        };
        let generation = found.generation;
        println!("cargo::rustc-cfg=embree{generation}");
        if let Some(lib) = &found.lib {
            println!("cargo::rustc-link-search=native={}", lib.display());
        }
        println!("cargo::rustc-link-lib=embree{generation}");

        let mut builder = bindgen::Builder::default()
            .header("wrapper.h")
            .allowlist_function("rtc.*")
            .allowlist_type("RTC.*")
            .allowlist_var("RTC.*")
            .rustified_enum("RTCError|RTCDeviceProperty")
            .derive_default(true)
            .layout_tests(true)
            .parse_callbacks(Box::new(bindgen::CargoCallbacks::new()));
        if generation == 4 {
            builder = builder.clang_arg("-DEMBRACE_EMBREE4");
        }
        if let Some(inc) = &found.include {
            builder = builder.clang_arg(format!("-I{}", inc.display()));
        }
        let bindings = builder.generate().unwrap_or_else(|e| {
            panic!("embrace: bindgen could not read the Embree {generation} headers ({e}); is libclang-dev installed?")
        });
        let out = PathBuf::from(env::var("OUT_DIR").expect("cargo sets OUT_DIR")).join("embree_bindings.rs");
        bindings.write_to_file(&out).unwrap_or_else(|e| panic!("embrace: cannot write {}: {e}", out.display()));
    }
}
