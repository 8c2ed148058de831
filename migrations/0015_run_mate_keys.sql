-- Schema version 15: a run's class-mate places in two tables, one row per run and mesh.
-- Version 13 kept each region's class-mates as (distance key, place) pairs in one blob per
-- mesh and scale. An added or removed mesh moves the places of nearly every region (it is
-- nearer than some class-mate of most) but the keys only of the meshes whose class-mates
-- changed, and the blobs of one mesh and scale (SHREC07: 19.5 KB) each took an overflow page
-- of their own: an add rewrote 31 MB of pairs in ~50 MB of pages. Now:
--   run_mate_keys: per run and mesh, for each of the run's scales (ascending scale index),
--     every point (in point order) and every other member of the mesh's class labelled in
--     the run (in mesh-id order), the uint32 distance key (the float32 distance's bits, -0
--     as 0), little-endian; rewritten only when the mesh's class-mates change;
--   run_ranks: the same entries' places (labelled meshes ahead, 0-based; ties by mesh id),
--     uint16 when every place is below 65,536, else uint32 (the lengths say which).
-- Only a run of every scale of its parameter set keeps them. The places kept by version 13
-- are dropped: a run's next recompute after an add or remove ranks every region once and
-- writes them anew.
DROP TABLE run_ranks;
CREATE TABLE run_mate_keys (
  run_id   INTEGER NOT NULL REFERENCES distinction_runs(id) ON DELETE CASCADE,
  mesh_id  INTEGER NOT NULL REFERENCES meshes(id) ON DELETE CASCADE,
  keys     BLOB NOT NULL,
  PRIMARY KEY (run_id, mesh_id)
) WITHOUT ROWID;
CREATE TABLE run_ranks (
  run_id   INTEGER NOT NULL REFERENCES distinction_runs(id) ON DELETE CASCADE,
  mesh_id  INTEGER NOT NULL REFERENCES meshes(id) ON DELETE CASCADE,
  ranks    BLOB NOT NULL,
  PRIMARY KEY (run_id, mesh_id)
) WITHOUT ROWID;
