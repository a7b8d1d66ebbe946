-- The service's tables. Times are unix milliseconds (INTEGER), JSON is TEXT, booleans are 0/1:
-- portable to Postgres (BIGINT / TEXT or JSONB / BOOLEAN) without changing the repositories' SQL.
-- Never edit once applied: add a new migration.

CREATE TABLE api_tokens (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    name TEXT NOT NULL,
    -- Lowercase hex SHA-256 of the bearer token; the token itself is never stored.
    token_sha256 TEXT NOT NULL UNIQUE,
    created_at INTEGER NOT NULL,
    last_used_at INTEGER,
    revoked_at INTEGER
);

CREATE TABLE jobs (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    kind TEXT NOT NULL,
    task TEXT,
    payload TEXT NOT NULL,
    status TEXT NOT NULL CHECK (status IN ('queued', 'running', 'succeeded', 'failed', 'canceled')),
    stage TEXT,
    iteration INTEGER,
    progress_done INTEGER NOT NULL DEFAULT 0,
    progress_total INTEGER NOT NULL DEFAULT 0,
    attempts INTEGER NOT NULL DEFAULT 0,
    max_attempts INTEGER NOT NULL DEFAULT 3,
    error TEXT,
    cancel_requested INTEGER NOT NULL DEFAULT 0,
    lease_owner TEXT,
    lease_expires_at INTEGER,
    -- JSON written by the worker on success: figures, dataset id, report file paths.
    result TEXT,
    created_at INTEGER NOT NULL,
    started_at INTEGER,
    finished_at INTEGER,
    updated_at INTEGER NOT NULL
);
CREATE INDEX jobs_status_id ON jobs (status, id);

CREATE TABLE job_events (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    job_id INTEGER NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    at INTEGER NOT NULL,
    kind TEXT NOT NULL,
    data TEXT NOT NULL
);
CREATE INDEX job_events_job_id ON job_events (job_id, id);

CREATE TABLE seeds (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    task TEXT NOT NULL,
    robot TEXT NOT NULL,
    object_id TEXT NOT NULL,
    env_id INTEGER NOT NULL,
    pose_id INTEGER NOT NULL,
    steps INTEGER NOT NULL,
    recorded_success INTEGER NOT NULL,
    -- Relative to the data directory.
    path TEXT NOT NULL,
    size_bytes INTEGER NOT NULL,
    sha256 TEXT NOT NULL,
    -- pending until the replay_seed job finishes: succeeded (replayed, success or not) or failed.
    replay_status TEXT NOT NULL DEFAULT 'pending',
    replay_success INTEGER,
    replay_steps INTEGER,
    replay_job_id INTEGER REFERENCES jobs (id),
    created_at INTEGER NOT NULL
);

CREATE TABLE datasets (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    job_id INTEGER REFERENCES jobs (id),
    task TEXT NOT NULL,
    source TEXT NOT NULL,
    -- Relative to the data directory.
    dir TEXT NOT NULL,
    config_hash TEXT NOT NULL,
    -- The paper's O, E, P and configuration count of the written trajectories.
    objects INTEGER NOT NULL,
    envs INTEGER NOT NULL,
    poses INTEGER NOT NULL,
    configs INTEGER NOT NULL,
    attempts INTEGER NOT NULL,
    successes INTEGER NOT NULL,
    created_at INTEGER NOT NULL
);

CREATE TABLE scenarios (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    dataset_id INTEGER NOT NULL REFERENCES datasets (id) ON DELETE CASCADE,
    scenario_index INTEGER NOT NULL,
    object_id TEXT NOT NULL,
    env_id INTEGER NOT NULL,
    pose_id INTEGER NOT NULL,
    attempts INTEGER NOT NULL,
    successes INTEGER NOT NULL,
    UNIQUE (dataset_id, scenario_index)
);

CREATE TABLE trajectories (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    dataset_id INTEGER NOT NULL REFERENCES datasets (id) ON DELETE CASCADE,
    -- The generator's content id (16 hex digits for A_EP).
    name TEXT NOT NULL,
    task TEXT NOT NULL,
    source TEXT NOT NULL,
    object_id TEXT NOT NULL,
    env_id INTEGER NOT NULL,
    pose_id INTEGER NOT NULL,
    iteration INTEGER NOT NULL,
    sim_seed TEXT NOT NULL,
    success INTEGER NOT NULL,
    length INTEGER NOT NULL,
    config_hash TEXT NOT NULL,
    parent TEXT,
    -- Relative to the data directory.
    path TEXT NOT NULL,
    size_bytes INTEGER NOT NULL,
    sha256 TEXT NOT NULL,
    created_at INTEGER NOT NULL,
    UNIQUE (dataset_id, name)
);
CREATE INDEX trajectories_filter ON trajectories (dataset_id, object_id, env_id, success);

CREATE TABLE policies (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    job_id INTEGER REFERENCES jobs (id),
    kind TEXT NOT NULL,
    task TEXT NOT NULL,
    iteration INTEGER NOT NULL,
    path TEXT NOT NULL,
    size_bytes INTEGER NOT NULL,
    sha256 TEXT NOT NULL,
    created_at INTEGER NOT NULL
);

CREATE TABLE evaluations (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    job_id INTEGER REFERENCES jobs (id),
    policy_id INTEGER REFERENCES policies (id),
    set_name TEXT NOT NULL,
    runs INTEGER NOT NULL,
    success_rate REAL NOT NULL,
    report TEXT NOT NULL,
    created_at INTEGER NOT NULL
);
