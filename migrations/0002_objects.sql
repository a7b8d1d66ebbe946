-- Uploaded objects (issue 25): the mesh as uploaded, what the user stated, and the result of
-- its prepare_object job (the catalog entry it became). Built-in objects stay in
-- assets/objects.json; GET /objects lists both.

CREATE TABLE objects (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    -- The catalog id (`u<id>_<name>`), set in the creating transaction.
    object_key TEXT UNIQUE,
    version INTEGER NOT NULL DEFAULT 1,
    name TEXT NOT NULL,
    category TEXT NOT NULL,
    -- JSON array of task names.
    tasks TEXT NOT NULL,
    -- Exactly one of the two is given.
    mass_kg REAL,
    density_kg_m3 REAL,
    friction REAL NOT NULL,
    restitution REAL NOT NULL,
    format TEXT NOT NULL,
    units TEXT NOT NULL,
    -- The file as uploaded, relative to the data directory.
    mesh_path TEXT NOT NULL,
    size_bytes INTEGER NOT NULL,
    sha256 TEXT NOT NULL,
    vertices INTEGER NOT NULL,
    triangles INTEGER NOT NULL,
    -- JSON [x, y, z] in metres.
    extents_m TEXT NOT NULL,
    closed INTEGER NOT NULL,
    mesh_volume_m3 REAL,
    -- pending until the prepare_object job ends: ready, rejected (a check failed: see
    -- reason), failed (the job failed) or canceled.
    status TEXT NOT NULL DEFAULT 'pending'
        CHECK (status IN ('pending', 'ready', 'rejected', 'failed', 'canceled')),
    reason TEXT,
    prepare_job_id INTEGER REFERENCES jobs (id),
    hull_count INTEGER,
    volume_m3 REAL,
    prepared_mass_kg REAL,
    -- The prepared catalog entry and its checks (JSON file), relative to the data directory.
    prepared_path TEXT,
    created_at INTEGER NOT NULL,
    prepared_at INTEGER
);
