//! Gives this crate's tests an rpath to libtorch; see crates/policy/build_rpath.rs.

include!("../policy/build_rpath.rs");

fn main() {
    emit_libtorch_rpath();
}
