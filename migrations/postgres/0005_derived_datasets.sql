-- Derived datasets (issue 24): a filter, merge, split or sample of stored datasets. `operation`
-- is the request that made one (JSON, with `part` for a split's halves); NULL for a dataset a
-- job produced. A derived dataset's trajectory rows point at its parents' files (no copies), so
-- a file is removed only with the last row that references it (`trajectories_path`).
ALTER TABLE datasets ADD COLUMN operation TEXT;

CREATE TABLE dataset_parents (
    dataset_id BIGINT NOT NULL REFERENCES datasets (id) ON DELETE CASCADE,
    position BIGINT NOT NULL,
    -- No foreign key: the lineage outlives a deleted parent.
    parent_id BIGINT NOT NULL,
    PRIMARY KEY (dataset_id, position)
);
CREATE INDEX dataset_parents_parent ON dataset_parents (parent_id);
CREATE INDEX trajectories_path ON trajectories (path);
