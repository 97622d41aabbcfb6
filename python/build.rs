//! With feature `denoise`, records an rpath to the Open Image Denoise that the `oidn` crate links
//! (OIDN_DIR/lib, as the library's build script does for its own binaries), so that the module
//! imports without LD_LIBRARY_PATH.

fn main() {
    println!("cargo::rerun-if-env-changed=OIDN_DIR");
    if std::env::var_os("CARGO_FEATURE_DENOISE").is_none() {
        return;
    }
    if let Some(dir) = std::env::var_os("OIDN_DIR") {
        let lib = std::path::Path::new(&dir).join("lib");
        if let Ok(lib) = lib.canonicalize() {
            println!("cargo::rustc-link-arg=-Wl,-rpath,{}", lib.display());
        }
    }
}
