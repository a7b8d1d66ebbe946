//! Gives the `dexfly-worker` binary an rpath to libtorch (flywheel jobs train policies with tch);
//! see crates/policy/build_rpath.rs.

include!("../crates/policy/build_rpath.rs");

fn main() {
    emit_libtorch_rpath();
}
