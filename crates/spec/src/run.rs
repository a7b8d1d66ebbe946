//! What a run is: the flywheel or one of its comparison rows, the preset sizes, and which objects
//! the A_EP of `D_i+1` edits onto.

vocabulary! {
    /// The flywheel and its comparison rows (paper Tables 2 and 4), all trained with the same
    /// base policy configuration and evaluated on the same `T_OEP`.
    #[derive(PartialOrd, Ord)]
    pub enum RunKind as "run kind" {
        /// The full loop: base + residual + A_EP.
        Flywheel,
    }
    /// The run kinds a baseline job may name: every [`RunKind`] but the flywheel itself.
    and its subset pub enum BaselineKind as "baseline kind" {
        /// 20 demos in one fixed scenario (scripted seed replayed with noise: different sim seeds).
        HumanDemoDefault,
        /// 20 demos across diverse scenarios.
        HumanDemoEnhanced,
        /// A_EP from the one seed across objects, environments and poses; no policy (DexMimicGen).
        ReplayOnlyDefault,
        /// The same from 10 seed demos.
        ReplayOnlyEnhanced,
        /// The loop without the residual policy (rollouts of the base alone).
        NoResidual,
        /// The loop without A_EP (D_i+1 = D_i ∪ D_O^i).
        NoAep,
        /// Neither.
        NoBoth,
    }
}

impl RunKind {
    /// Runs the iterative loop (as opposed to building one dataset and training once).
    pub fn is_loop(self) -> bool {
        matches!(
            self,
            RunKind::Flywheel | RunKind::NoResidual | RunKind::NoAep | RunKind::NoBoth
        )
    }

    pub fn uses_residual(self) -> bool {
        matches!(self, RunKind::Flywheel | RunKind::NoAep)
    }

    pub fn uses_aep(self) -> bool {
        matches!(self, RunKind::Flywheel | RunKind::NoResidual)
    }

    /// The label the paper's tables use.
    pub fn label(self) -> &'static str {
        match self {
            RunKind::Flywheel => "DexFlyWheel (ours)",
            RunKind::HumanDemoDefault => "Human Demo (Default)",
            RunKind::HumanDemoEnhanced => "Human Demo (Enhanced)",
            RunKind::ReplayOnlyDefault => "DexMimicGen (Default)",
            RunKind::ReplayOnlyEnhanced => "DexMimicGen (Enhanced)",
            RunKind::NoResidual => "w/o residual",
            RunKind::NoAep => "w/o A_EP",
            RunKind::NoBoth => "w/o both",
        }
    }
}

vocabulary! {
    /// The loop ablations a flywheel job may run instead of the full loop.
    pub enum Ablation as "ablation" into RunKind {
        NoResidual,
        NoAep,
        NoBoth,
    }
}

vocabulary! {
    /// Run sizes: `smoke` (seconds to minutes, for tests: no policy succeeds), `quick` (a
    /// 2-iteration flywheel in a quarter of an hour on 2 cores, the first real run to try) or
    /// `paper` (the paper's counts).
    #[derive(Default)]
    pub enum Preset as "preset" {
        #[default]
        Smoke,
        Quick,
        Paper,
    }
}

vocabulary! {
    /// Which objects the A_EP stage that makes `D_i+1` edits the data onto.
    #[derive(Default)]
    pub enum AepObjects as "aep objects" {
        /// The paper's loop: only objects that `D_i ∪ D_O^i` already holds. A_EP varies
        /// environments and poses; new objects come in only through successful policy rollouts,
        /// so an object every rollout failed on never enters the data.
        #[default]
        Collected,
        /// Our extension: every object introduced so far (those of `D_i` and iteration i's new
        /// ones). An object the rollouts missed gets the nearest-pose demo of another object
        /// edited onto it, as the replay-only baseline does, and is kept only if that replay
        /// succeeds in simulation. Objects the rollouts collected still use their own rollouts
        /// as sources.
        Introduced,
    }
}

impl AepObjects {
    pub fn is_collected(&self) -> bool {
        *self == AepObjects::Collected
    }
}
#[cfg(test)]
mod tests {
    use super::*;
    use strum::IntoEnumIterator;

    #[test]
    fn baseline_kinds_and_ablations_keep_their_run_kind_names() {
        for k in BaselineKind::iter() {
            assert_eq!(RunKind::from(k).as_str(), <&str>::from(k));
        }
        for a in Ablation::iter() {
            let k = RunKind::from(a);
            assert_eq!(k.as_str(), <&str>::from(a));
            assert!(k.is_loop() && k != RunKind::Flywheel);
        }
        // Every run kind but the flywheel is a baseline kind.
        let baselines: Vec<RunKind> = BaselineKind::iter().map(RunKind::from).collect();
        for k in RunKind::iter() {
            assert_eq!(baselines.contains(&k), k != RunKind::Flywheel, "{k}");
        }
    }

    #[test]
    fn names_parse_back() {
        for k in RunKind::iter() {
            assert_eq!(k.as_str().parse::<RunKind>(), Ok(k));
        }
        assert_eq!(
            "bogus".parse::<AepObjects>().unwrap_err().to_string(),
            "unknown aep objects `bogus` (one of: collected, introduced)"
        );
    }
}
