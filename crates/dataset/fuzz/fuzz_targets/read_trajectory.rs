//! Any byte string fed to `read_bytes` must give a trajectory or a typed error: never a panic,
//! an abort, unbounded memory (libFuzzer's -rss_limit_mb) or a hang (-timeout).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(traj) = dexfly_dataset::read_bytes(data) {
        // Whatever the reader accepts, the writer must accept and reproduce.
        let bytes = dexfly_dataset::write_bytes(&traj).expect("accepted trajectories re-encode");
        let again = dexfly_dataset::read_bytes(&bytes).expect("re-encoded files read back");
        assert_eq!(again, traj);
    }
});
