//! Finite-mode collection (paper appendix "Trajectory Collection Strategy"): per scenario try up
//! to `max_tries` times, stop at `successes_per_scenario`, flag the scenario failed otherwise;
//! then downsample the kept successes to the target count. Scenarios run on worker threads; the
//! outcome does not depend on how many, because an attempt's result depends only on its
//! (scenario, try) and results are returned in (scenario, try) order.
//!
//! A run with a target tops up: while its successes fall short, [`next_round`] sizes another
//! round of fresh scenarios from the counts alone (so the rounds, like the attempts, do not
//! depend on the thread count), until the target is in, the attempt cap leaves no room for a
//! scenario's `max_tries`, or no fresh scenario is left. [`Fill`] says which.

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// The finite mode's two numbers; also the flywheel's rollout knobs (`run.json`'s `rollout`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct FiniteMode {
    /// Attempts per scenario at most ("try time", paper: 10).
    pub max_tries: u32,
    /// Successes after which a scenario stops ("success threshold", paper: 4).
    pub successes_per_scenario: u32,
}

/// Why a run with a target stopped drawing scenarios.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stopped {
    /// The successes reached the target.
    Target,
    /// Another scenario could pass the attempt cap.
    Cap,
    /// Every allowed scenario of the factor space had been drawn.
    Space,
}

impl Stopped {
    /// The name the JSON writes.
    pub fn as_str(self) -> &'static str {
        match self {
            Stopped::Target => "target",
            Stopped::Cap => "cap",
            Stopped::Space => "space",
        }
    }
}

/// How a run with a target filled it: the counts behind [`Stopped`].
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Fill {
    pub target: usize,
    /// Trajectories kept: min(successes, target).
    pub reached: usize,
    pub successes: usize,
    pub attempts: usize,
    /// The attempt cap (`max_attempts`, or the fixed budget scenarios × max_tries).
    pub cap: usize,
    /// Scenarios drawn in all rounds.
    pub scenarios: usize,
    /// Rounds run (1: the first sample was enough or nothing more could be drawn).
    pub rounds: usize,
    pub stopped: Stopped,
}

/// What a run with a target does after a round.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Next {
    Stop(Stopped),
    /// Draw this many fresh scenarios (if the space has them).
    Draw(usize),
}

/// The next step after `scenarios` scenarios made `attempts` attempts and `successes`
/// successes: stop at the target, or when the cap has no room for one more scenario's
/// `max_tries`; otherwise as many scenarios as the success rate so far says the target is
/// missing (as many again as so far without a success), within the cap.
pub fn next_round(
    target: usize,
    cap: usize,
    mode: FiniteMode,
    scenarios: usize,
    attempts: usize,
    successes: usize,
) -> Next {
    if successes >= target {
        return Next::Stop(Stopped::Target);
    }
    let room = cap.saturating_sub(attempts) / mode.max_tries.max(1) as usize;
    if room == 0 {
        return Next::Stop(Stopped::Cap);
    }
    let missing = target - successes;
    let want = if successes == 0 {
        scenarios.max(1)
    } else {
        (missing * scenarios.max(1)).div_ceil(successes)
    };
    Next::Draw(want.clamp(1, room))
}

/// One attempt's result with whatever the attempt function returned alongside.
#[derive(Debug, Clone, PartialEq)]
pub struct Attempt<T> {
    pub scenario: usize,
    pub try_index: u32,
    pub success: bool,
    pub value: T,
}

/// All attempts of one scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioOutcome<T> {
    pub scenario: usize,
    /// In try order.
    pub attempts: Vec<Attempt<T>>,
    pub successes: u32,
    /// Reached `successes_per_scenario`; otherwise the scenario is flagged failed.
    pub ok: bool,
}

/// Run `attempt(scenario, try)` in finite mode over `scenarios` scenarios with `threads` workers
/// (each takes whole scenarios, tries in order). `on_done` sees each scenario as it finishes (in
/// completion order, for progress only). The first error stops the run and is returned.
pub fn collect<T, A, D>(
    scenarios: usize,
    mode: FiniteMode,
    threads: usize,
    attempt: A,
    on_done: D,
) -> Result<Vec<ScenarioOutcome<T>>>
where
    T: Send,
    A: Fn(usize, u32) -> Result<(bool, T)> + Sync,
    D: Fn(&ScenarioOutcome<T>) + Sync,
{
    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let results: Mutex<Vec<Option<ScenarioOutcome<T>>>> =
        Mutex::new((0..scenarios).map(|_| None).collect());
    let first_error: Mutex<Option<(usize, Error)>> = Mutex::new(None);

    let run_scenario = |s: usize| -> Result<ScenarioOutcome<T>> {
        let mut out = ScenarioOutcome {
            scenario: s,
            attempts: Vec::new(),
            successes: 0,
            ok: false,
        };
        for try_index in 0..mode.max_tries {
            if stop.load(Ordering::Relaxed) {
                break;
            }
            let (success, value) = attempt(s, try_index)?;
            out.successes += u32::from(success);
            out.attempts.push(Attempt {
                scenario: s,
                try_index,
                success,
                value,
            });
            if out.successes >= mode.successes_per_scenario {
                out.ok = true;
                break;
            }
        }
        Ok(out)
    };
    let worker = || {
        loop {
            if stop.load(Ordering::Relaxed) {
                return;
            }
            let s = next.fetch_add(1, Ordering::Relaxed);
            if s >= scenarios {
                return;
            }
            match run_scenario(s) {
                Ok(outcome) => {
                    on_done(&outcome);
                    lock(&results)[s] = Some(outcome);
                }
                Err(e) => {
                    stop.store(true, Ordering::Relaxed);
                    let mut slot = lock(&first_error);
                    // Keep the error of the lowest scenario seen, so the reported reason is
                    // the same whatever the thread count, as far as it can be.
                    if slot.as_ref().is_none_or(|(at, _)| s < *at) {
                        *slot = Some((s, e));
                    }
                    return;
                }
            }
        }
    };

    let threads = threads.clamp(1, scenarios.max(1));
    let panicked = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads).map(|_| scope.spawn(worker)).collect();
        handles
            .into_iter()
            .filter_map(|h| h.join().err())
            .map(|p| panic_message(&*p))
            .next()
    });
    if let Some(msg) = panicked {
        return Err(Error::Worker(msg));
    }
    if let Some((_, e)) = first_error.into_inner().unwrap_or_else(|p| p.into_inner()) {
        return Err(e);
    }
    let results = results.into_inner().unwrap_or_else(|p| p.into_inner());
    Ok(results.into_iter().flatten().collect())
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    // A worker that panicked while holding the lock is reported through its join; the data it
    // guarded is only ever replaced whole, so it stays usable.
    m.lock().unwrap_or_else(|p| p.into_inner())
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

/// Indices (ascending) of the `target` items kept out of `n`, uniformly without replacement;
/// all of them when `target` is `None` or not smaller than `n`.
pub fn downsample(n: usize, target: Option<usize>, seed: u64) -> Vec<usize> {
    match target {
        Some(k) if k < n => {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut idx = rand::seq::index::sample(&mut rng, n, k).into_vec();
            idx.sort_unstable();
            idx
        }
        _ => (0..n).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PAPER: FiniteMode = FiniteMode {
        max_tries: 10,
        successes_per_scenario: 4,
    };

    /// Scenario s succeeds on tries where (s + try) % period == 0; period = s % 4 + 1.
    fn fake(s: usize, t: u32) -> Result<(bool, u64)> {
        let period = s % 4 + 1;
        Ok((
            (s + t as usize).is_multiple_of(period),
            (s * 100) as u64 + u64::from(t),
        ))
    }

    #[test]
    fn stops_at_the_threshold_and_flags_after_max_tries() {
        let out = collect(8, PAPER, 2, fake, |_| {}).unwrap();
        assert_eq!(out.len(), 8);
        for o in &out {
            let period = o.scenario % 4 + 1;
            match period {
                // Always succeeds: 4 tries, ok.
                1 => assert_eq!((o.attempts.len(), o.successes, o.ok), (4, 4, true)),
                // Every other try: successes at 4 of the first 7 or 8 tries.
                2 => {
                    assert!(o.ok && o.successes == 4);
                    assert!(o.attempts.len() <= 8 && o.attempts.last().unwrap().success);
                }
                // Every third try: 10 tries hold 3 or 4 successes.
                3 => assert!(o.attempts.len() == 10 || o.ok),
                // Every fourth: at most 3 successes in 10 tries: flagged failed.
                _ => assert_eq!((o.attempts.len(), o.ok), (10, false)),
            }
            let tries: Vec<u32> = o.attempts.iter().map(|a| a.try_index).collect();
            assert_eq!(tries, (0..tries.len() as u32).collect::<Vec<_>>());
        }
        let never = collect(3, PAPER, 2, |_, _| Ok((false, ())), |_| {}).unwrap();
        assert!(never.iter().all(|o| o.attempts.len() == 10 && !o.ok));
    }

    #[test]
    fn results_do_not_depend_on_thread_count() {
        let one = collect(13, PAPER, 1, fake, |_| {}).unwrap();
        for threads in [2, 3, 8] {
            assert_eq!(one, collect(13, PAPER, threads, fake, |_| {}).unwrap());
        }
    }

    #[test]
    fn an_error_stops_the_run() {
        let r = collect(
            6,
            PAPER,
            2,
            |s, _| {
                if s == 3 {
                    Err(Error::NoScenarios)
                } else {
                    Ok((true, ()))
                }
            },
            |_| {},
        );
        assert!(matches!(r, Err(Error::NoScenarios)));
    }

    #[test]
    fn rounds_stop_at_the_target_or_the_cap_and_never_pass_the_cap() {
        let m = PAPER;
        assert_eq!(
            next_round(20, 400, m, 5, 50, 20),
            Next::Stop(Stopped::Target)
        );
        // 5 scenarios gave 10 of 20: 5 more, within the cap's room (350 / 10 = 35).
        assert_eq!(next_round(20, 400, m, 5, 50, 10), Next::Draw(5));
        // No success yet: as many again.
        assert_eq!(next_round(20, 400, m, 5, 50, 0), Next::Draw(5));
        // The cap has room for 2 scenarios of 10 tries, then none.
        assert_eq!(next_round(100, 70, m, 5, 50, 1), Next::Draw(2));
        assert_eq!(next_round(100, 59, m, 5, 50, 1), Next::Stop(Stopped::Cap));
    }

    /// A top-up loop over a fake attempt function where scenario s succeeds once in 4 tries
    /// when s is even and never when odd: the fixed budget of 4 scenarios (2 successes) misses
    /// a target of 5, the rounds reach it without passing the cap, on any thread count.
    #[test]
    fn a_top_up_reaches_a_target_the_fixed_budget_misses() {
        let mode = FiniteMode {
            max_tries: 4,
            successes_per_scenario: 1,
        };
        let attempt = |s: usize, t: u32| Ok((s.is_multiple_of(2) && t == 3, ()));
        let run = |threads: usize, cap: usize| {
            let (mut n, mut attempts, mut successes, mut rounds) = (4usize, 0, 0, 0);
            let mut from = 0;
            let stopped = loop {
                let out =
                    collect(n - from, mode, threads, |s, t| attempt(from + s, t), |_| {}).unwrap();
                rounds += 1;
                attempts += out.iter().map(|o| o.attempts.len()).sum::<usize>();
                successes += out.iter().map(|o| o.successes as usize).sum::<usize>();
                match next_round(5, cap, mode, n, attempts, successes) {
                    Next::Stop(why) => break why,
                    Next::Draw(k) => {
                        from = n;
                        n += k;
                    }
                }
            };
            (stopped, successes, attempts, rounds)
        };
        let fixed = run(2, 16);
        assert_eq!(fixed, (Stopped::Cap, 2, 16, 1), "the fixed budget misses");
        let (stopped, successes, attempts, rounds) = run(2, 64);
        assert_eq!(stopped, Stopped::Target);
        assert!(successes >= 5 && attempts <= 64 && rounds > 1);
        assert_eq!(run(1, 64), run(3, 64));
    }

    #[test]
    fn downsampling_keeps_the_target_count() {
        let kept = downsample(37, Some(20), 5);
        assert_eq!(kept.len(), 20);
        assert!(kept.windows(2).all(|w| w[0] < w[1]) && kept[19] < 37);
        assert_eq!(kept, downsample(37, Some(20), 5));
        assert_eq!(downsample(10, Some(20), 5), (0..10).collect::<Vec<_>>());
        assert_eq!(downsample(10, None, 5).len(), 10);
    }
}
