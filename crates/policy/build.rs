//! Gives this crate's tests, examples and benches an rpath to libtorch; see build_rpath.rs.

include!("build_rpath.rs");

fn main() {
    emit_libtorch_rpath();
}
