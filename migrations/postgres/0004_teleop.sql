-- Live teleoperation (issue 21). `workers`: each worker's live lane announces itself here every
-- few seconds, so the server can answer at once whether a live session can start (a row seen in
-- the last 10 s with a free slot). `teleop_sessions`: the key a `teleop` job's worker presents
-- when it dials the server's bridge (kept out of the job's payload, which the API shows).
CREATE TABLE workers (
    id TEXT PRIMARY KEY,
    live_slots BIGINT NOT NULL,
    seen_at BIGINT NOT NULL
);

CREATE TABLE teleop_sessions (
    job_id BIGINT PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
    worker_key TEXT NOT NULL,
    created_at BIGINT NOT NULL
);
