//! The pure part of every format's check: dimension names and counts against a task's layout,
//! and which task a dataset is when the file does not say (the layout that fits, or the one that
//! came closest for the error message).

use dexfly_core::Task;

use crate::{FormatError, Result};

/// A failed check. `at` is its position in the format's stable check order: the task whose
/// checks got furthest names the mismatch when no layout fits.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Miss {
    pub at: usize,
    pub feature: String,
    pub message: String,
}

impl From<Miss> for FormatError {
    fn from(m: Miss) -> Self {
        FormatError::Mismatch {
            feature: m.feature,
            message: m.message,
        }
    }
}

/// Numbers the checks of one pass in the order they run.
#[derive(Debug, Default)]
pub(crate) struct Checks {
    at: usize,
}

impl Checks {
    /// Counts one check; `Err` names `feature` with `message` when `ok` is false.
    pub fn check(
        &mut self,
        ok: bool,
        feature: impl FnOnce() -> String,
        message: impl FnOnce() -> String,
    ) -> Result<(), Miss> {
        self.at += 1;
        if ok {
            Ok(())
        } else {
            Err(self.miss(feature(), message()))
        }
    }

    /// Counts one check whose message (if any) was already worked out.
    pub fn outcome<T>(&mut self, feature: &str, outcome: Result<T, String>) -> Result<T, Miss> {
        self.at += 1;
        outcome.map_err(|message| self.miss(feature.to_owned(), message))
    }

    pub fn miss(&self, feature: String, message: String) -> Miss {
        Miss {
            at: self.at,
            feature,
            message,
        }
    }
}

/// `found` against the layout's `expected` names: the count first, then the first name that
/// differs, e.g. `names[14] is "foo", the grasp layout has "right.joint2.pos"`.
pub(crate) fn names(found: &[String], expected: &[String], task: Task) -> Result<(), String> {
    if found.len() != expected.len() {
        return Err(format!(
            "{} names, the {task} layout has {}",
            found.len(),
            expected.len()
        ));
    }
    match found.iter().zip(expected).position(|(f, e)| f != e) {
        None => Ok(()),
        Some(i) => Err(format!(
            "names[{i}] is {:?}, the {task} layout has {:?}",
            found[i], expected[i]
        )),
    }
}

/// A vector's length against the layout's: `57 dimensions, the grasp layout has 58`.
pub(crate) fn dims(found: usize, expected: usize, task: Task, unit: &str) -> Result<(), String> {
    if found == expected {
        Ok(())
    } else {
        Err(format!("{found} {unit}, the {task} layout has {expected}"))
    }
}

/// The task of a dataset: `hint` when given (contradicting the dataset's own `recorded` task is
/// a mismatch of the feature that records it), else the recorded one, else the one task whose
/// layout passes `check`. With no layout passing, the task whose checks got furthest (the first
/// such in [`Task::ALL`] order) names the mismatch; with several, the task is ambiguous.
pub(crate) fn decide_task<T>(
    hint: Option<Task>,
    recorded: Option<(Task, &str)>,
    check: impl Fn(Task) -> Result<T, Miss>,
) -> Result<(Task, T)> {
    if let (Some(h), Some((r, feature))) = (hint, recorded)
        && h != r
    {
        return Err(FormatError::mismatch(
            feature,
            format!("the dataset is a {r} dataset, the task given is {h}"),
        ));
    }
    if let Some(task) = hint.or(recorded.map(|(t, _)| t)) {
        return Ok((task, check(task)?));
    }
    let mut fits = Vec::new();
    let mut closest: Option<Miss> = None;
    for task in Task::ALL {
        match check(task) {
            Ok(v) => fits.push((task, v)),
            Err(m) => {
                if closest.as_ref().is_none_or(|c| m.at > c.at) {
                    closest = Some(m);
                }
            }
        }
    }
    match fits.len() {
        1 => Ok(fits.pop().expect("one fit")),
        0 => Err(closest.expect("every task was checked").into()),
        _ => Err(FormatError::AmbiguousTask {
            candidates: fits.into_iter().map(|(t, _)| t).collect(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dexfly_core::Layout;

    #[test]
    fn names_report_the_count_then_the_first_difference() {
        let expected = Layout::of(Task::Grasp).obs_names();
        assert_eq!(names(&expected, &expected, Task::Grasp), Ok(()));
        let short = &expected[..57];
        assert_eq!(
            names(short, &expected, Task::Grasp).unwrap_err(),
            "57 names, the grasp layout has 58"
        );
        let mut renamed = expected.clone();
        renamed[14] = "foo".into();
        renamed[20] = "bar".into();
        assert_eq!(
            names(&renamed, &expected, Task::Grasp).unwrap_err(),
            format!(
                "names[14] is \"foo\", the grasp layout has {:?}",
                expected[14]
            )
        );
        assert_eq!(
            dims(57, 58, Task::Grasp, "dimensions").unwrap_err(),
            "57 dimensions, the grasp layout has 58"
        );
    }

    /// A check that passes for the tasks in `fit` and otherwise fails at `at(task)`.
    fn fake(fit: &'static [Task], at: fn(Task) -> usize) -> impl Fn(Task) -> Result<(), Miss> {
        move |t| {
            if fit.contains(&t) {
                Ok(())
            } else {
                Err(Miss {
                    at: at(t),
                    feature: format!("f-{t}"),
                    message: "no".into(),
                })
            }
        }
    }

    #[test]
    fn the_task_is_the_hint_the_record_or_the_one_layout_that_fits() {
        let none = fake(&[], |_| 0);
        // A hint or a recorded task is checked, not searched for.
        let e = decide_task(Some(Task::Pour), None, &none).unwrap_err();
        assert_eq!(e.feature(), Some("f-pour"));
        let e = decide_task(None, Some((Task::Lift, "dexfly.task")), &none).unwrap_err();
        assert_eq!(e.feature(), Some("f-lift"));
        let e =
            decide_task(Some(Task::Grasp), Some((Task::Lift, "dexfly.task")), &none).unwrap_err();
        assert_eq!(e.feature(), Some("dexfly.task"));
        assert!(e.to_string().contains("lift dataset"), "{e}");

        let lift = fake(&[Task::Lift], |_| 0);
        assert_eq!(decide_task(None, None, &lift).unwrap().0, Task::Lift);
        let both = fake(&[Task::Lift, Task::Handover], |_| 0);
        let e = decide_task(None, None, &both).unwrap_err();
        assert_eq!(
            e,
            FormatError::AmbiguousTask {
                candidates: vec![Task::Lift, Task::Handover]
            }
        );
        assert_eq!(
            e.to_string(),
            "the dataset fits the layouts of lift and handover: name its task"
        );
        assert_eq!(
            decide_task(Some(Task::Handover), None, &both).unwrap().0,
            Task::Handover
        );
        // No fit: the task that got furthest names the mismatch, the first of equals.
        let furthest = fake(&[], |t| if t == Task::Pour { 5 } else { 2 });
        let e = decide_task(None, None, &furthest).unwrap_err();
        assert_eq!(e.feature(), Some("f-pour"));
        let e = decide_task(None, None, fake(&[], |_| 1)).unwrap_err();
        assert_eq!(e.feature(), Some("f-grasp"));
    }
}
