//! Gives the `dexfly` binary an rpath to libtorch (train subcommands link tch); see
//! crates/policy/build_rpath.rs.

include!("../policy/build_rpath.rs");

fn main() {
    emit_libtorch_rpath();
}
