//! Crash-test hook (tests/python/test_service_e2e.py): with `DEXFLY_FAULT_HOLD_STAGE=<stage>` in
//! its environment, this worker stops making progress half-way through the first run of that
//! stage. It reports that progress, prints `fault hook: holding in stage <stage>` to stderr and
//! parks the job's thread for good (heartbeats go on), so a test can `kill -9` it at a known
//! point of a long stage instead of racing it. Unset, it does nothing.

use std::sync::OnceLock;

use dexfly_store::Progress;

fn stage() -> Option<&'static str> {
    static STAGE: OnceLock<Option<String>> = OnceLock::new();
    STAGE
        .get_or_init(|| {
            std::env::var("DEXFLY_FAULT_HOLD_STAGE")
                .ok()
                .filter(|s| !s.is_empty())
        })
        .as_deref()
}

/// Whether this report is the hold point: the stage's first report at or past half its work
/// (a stage read back from its marker never is).
pub fn is_hold_point(p: &Progress) -> bool {
    stage() == Some(p.stage.as_str())
        && p.detail.get("skipped").is_none()
        && (p.total <= 0 || p.done * 2 >= p.total)
}

/// Never returns.
pub fn hold(p: &Progress) -> ! {
    eprintln!(
        "fault hook: holding in stage {} ({}/{})",
        p.stage, p.done, p.total
    );
    loop {
        std::thread::park();
    }
}
