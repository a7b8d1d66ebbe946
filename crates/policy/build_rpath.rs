// Shared by every crate whose binaries, tests or examples link libtorch (include! it from build.rs).
//
// torch-sys links libtorch dynamically and sets an rpath only on its own C++ shim, so without
// this a binary needs LD_LIBRARY_PATH to start (tch issue #767). torch-sys declares
// `links = "tch"` and prints `cargo:libtorch_lib=DIR`, which Cargo hands to the build script of
// every crate that depends on torch-sys DIRECTLY as `DEP_TCH_LIBTORCH_LIB`. `--no-as-needed` keeps
// `libtorch.so` (and through it the CUDA backend) in the binary although no Rust symbol
// references it, otherwise `Device::cuda_if_available()` silently reports no GPU.
//
// `cargo:rustc-link-arg` only reaches the targets of the package whose build script prints it,
// hence one copy of this call per package that builds binaries.

/// Prints the linker arguments that give this package's binaries, tests and examples an rpath to
/// libtorch. Does nothing (with a build warning) when torch-sys did not report its library dir.
fn emit_libtorch_rpath() {
    println!("cargo:rerun-if-env-changed=DEP_TCH_LIBTORCH_LIB");
    match std::env::var("DEP_TCH_LIBTORCH_LIB") {
        Ok(dir) if !dir.is_empty() => {
            println!("cargo:rustc-link-arg=-Wl,-rpath={dir}");
            println!("cargo:rustc-link-arg=-Wl,--no-as-needed");
            println!("cargo:rustc-link-arg=-L{dir}");
            println!("cargo:rustc-link-arg=-ltorch");
        }
        _ => println!(
            "cargo:warning=DEP_TCH_LIBTORCH_LIB not set (does this package depend on torch-sys \
             directly?): binaries will need LD_LIBRARY_PATH to find libtorch"
        ),
    }
}
