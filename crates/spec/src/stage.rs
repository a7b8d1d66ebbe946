//! The stages a job reports progress in: the flywheel's, in the words of the paper, and the
//! single-stage jobs'.

vocabulary! {
    /// A stage of a job (`jobs.stage`, progress events, `DEXFLY_FAULT_HOLD_STAGE`).
    pub enum Stage as "stage" {
        /// A_EP from the seed (or a baseline's data generation) → D_1.
        Warmup,
        DatasetStats,
        TrainBase,
        TrainResidual,
        EvalObjects,
        EvalOep,
        Rollout,
        /// A_EP → D_i+1 in the flywheel; the whole of an augment job.
        Augment,
        Report,
        /// A seed replay job (`replay_seed`).
        Replay,
        /// An export job (`export`): episodes written of the dataset's trajectories.
        Export,
        /// A `prepare_object` job: decomposition, drop test, seed replays.
        PrepareObject,
        /// A `retarget_seed` job: hand tracking retargeted and simulated into a seed.
        Retarget,
        /// A live teleoperation session (`teleop`): control steps recorded of the horizon.
        Teleop,
        /// A failed attempt simulated again (`replay_failure`).
        ReplayFailure,
        /// An `import` job: episodes read of the dataset.
        Import,
    }
}
