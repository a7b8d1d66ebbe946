//! Small checks the catalog validations share; each failure is a message naming the field.

pub(super) fn check(ok: bool, msg: impl FnOnce() -> String) -> Result<(), String> {
    if ok { Ok(()) } else { Err(msg()) }
}

pub(super) fn positive(v: f32, what: &str) -> Result<(), String> {
    check(v.is_finite() && v > 0.0, || {
        format!("{what} must be positive and finite, got {v}")
    })
}

pub(super) fn unit_interval(v: &[f32], what: &str) -> Result<(), String> {
    check(v.iter().all(|c| (0.0..=1.0).contains(c)), || {
        format!("{what} components must be in 0..=1, got {v:?}")
    })
}
