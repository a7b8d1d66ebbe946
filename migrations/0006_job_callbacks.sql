-- Job callbacks (issue 24): a job may carry URLs that the server POSTs a signed JSON summary to
-- once the job has ended. One row per requested delivery (a joined export job may gather
-- several). `state`: pending until a 2xx (delivered) or the last retry (failed). `next_at` is
-- when a server may try next; a server takes a delivery by moving it forward in one statement,
-- so two servers on one database do not both send it.
CREATE TABLE job_callbacks (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    job_id INTEGER NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    url TEXT NOT NULL,
    -- The HMAC-SHA256 key of the signature header (the caller's, or made for it and shown once).
    secret TEXT NOT NULL,
    state TEXT NOT NULL DEFAULT 'pending',
    attempts INTEGER NOT NULL DEFAULT 0,
    next_at INTEGER NOT NULL,
    last_status INTEGER,
    last_error TEXT,
    delivered_at INTEGER,
    created_at INTEGER NOT NULL
);
CREATE INDEX job_callbacks_due ON job_callbacks (state, next_at);
CREATE INDEX job_callbacks_job ON job_callbacks (job_id);
