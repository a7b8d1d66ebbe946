-- Where a seed came from: `seed` (an uploaded MCAP, scripted or recorded elsewhere) or `teleop`
-- (a hand-tracking recording retargeted by a `retarget_seed` job). Rows from before this column
-- are uploads.
ALTER TABLE seeds ADD COLUMN source TEXT NOT NULL DEFAULT 'seed';
