-- The failure browser (issue 24): every failed A_EP attempt and rollout of a job, registered in
-- the job's finishing transaction from the run's `attempts.jsonl` / `rollouts.jsonl`. `kind` is
-- the success test's condition missed (`lift_short`, ...), `reason` the same in words with its
-- numbers. `record` is the attempt's record as the run wrote it: with `dir` (the A_EP output or
-- rollout folder) what a re-simulation reads. `file`: the failed attempt's trajectory, kept by
-- the run (`keep_failed`) or written by a `replay_failure` job.
CREATE TABLE failures (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    job_id INTEGER NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    stage TEXT NOT NULL,
    iteration INTEGER,
    dir TEXT NOT NULL,
    scenario_index INTEGER NOT NULL,
    try_index INTEGER NOT NULL,
    object_id TEXT NOT NULL,
    env_id INTEGER NOT NULL,
    pose_id INTEGER NOT NULL,
    sim_seed TEXT NOT NULL,
    source TEXT NOT NULL,
    kind TEXT NOT NULL,
    reason TEXT NOT NULL,
    steps INTEGER NOT NULL,
    record TEXT NOT NULL,
    file TEXT,
    created_at INTEGER NOT NULL
);
CREATE INDEX failures_job ON failures (job_id, object_id, kind);
