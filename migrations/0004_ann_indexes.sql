-- Schema version 4: faster mesh removal, approximate distinction runs, FLANN indexes.

-- Deleting a mesh cascades into profiles (by mesh_id and by target_id) and into
-- distinctions (by region_id). Neither column leads its table's key, so without these
-- indexes every cascade scanned the whole table (removing one SHREC mesh: 3.8 s, with them 1.5 s).
CREATE INDEX profiles_by_mesh ON profiles(mesh_id);
CREATE INDEX distinctions_by_region ON distinctions(region_id);

-- How a run ranked the meshes: 'exact' (every stored profile) or 'approx' (each descriptor's
-- `neighbors` nearest descriptors by the FLANN index; meshes not among them are unranked,
-- see README "Approximate distinction").
ALTER TABLE distinction_runs ADD COLUMN method TEXT NOT NULL DEFAULT 'exact';
ALTER TABLE distinction_runs ADD COLUMN neighbors INTEGER;

-- A FLANN index over the descriptors of one scale of a parameter set, kept up to date as
-- meshes come and go. Points are numbered in insertion order; `slots` maps each to its region
-- (0 once removed: removal is lazy). The first built_points are FLANN's tree, later ones are
-- searched exhaustively beside it until the next rebuild. The saved index does not hold the
-- vectors: they are the descriptors rows, handed over in slot order when it is loaded.
CREATE TABLE ann_indexes (
  id                INTEGER PRIMARY KEY,
  parameter_set_id  INTEGER NOT NULL REFERENCES parameter_sets(id) ON DELETE CASCADE,
  scale_index       INTEGER NOT NULL,
  algorithm         TEXT NOT NULL,      -- FLANN index and build parameters, e.g. 'kmeans branching=32 iterations=5'
  flann_version     TEXT NOT NULL,      -- of the FLANN that wrote index_data
  dimension         INTEGER NOT NULL,
  slots             BLOB NOT NULL,      -- int64 region id per FLANN point; 0: removed
  built_points      INTEGER NOT NULL,   -- points in FLANN's tree (rebuilt when additions reach 1/8 of it or half of it is removed)
  index_data        BLOB NOT NULL,      -- FLANN saveIndex stream (LZ4), without the dataset
  index_sha256      TEXT NOT NULL,      -- of index_data: checked before FLANN reads it
  updated_at        TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
  UNIQUE (parameter_set_id, scale_index)
);
