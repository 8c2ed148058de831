-- Schema version 13: what lets an added or removed mesh re-score a region from that mesh's
-- distances alone (docs/distinction.md "Incremental recompute").
-- run_ranks: per exact run, mesh and scale, each region's class-mates in its ranked list: for
-- every point (in point order) and every other member of the mesh's class labelled in the
-- run (in mesh-id order), a uint32 distance key (the float32 distance's bits, -0 as 0) and a
-- uint32 rank (labelled meshes ahead of it, 0-based; ties by mesh id), little-endian. Written
-- with the run's scores; a run computed before this version has none, and its next recompute
-- after an add or remove ranks every region (and writes them).
CREATE TABLE run_ranks (
  run_id       INTEGER NOT NULL REFERENCES distinction_runs(id) ON DELETE CASCADE,
  mesh_id      INTEGER NOT NULL REFERENCES meshes(id) ON DELETE CASCADE,
  scale_index  INTEGER NOT NULL,
  ranks        BLOB NOT NULL,
  PRIMARY KEY (run_id, mesh_id, scale_index)
) WITHOUT ROWID;
-- Meshes removed since the last exact recompute. `distinct remove` keeps the profile pairs of
-- the other meshes to a removed mesh (its own rows go): the next exact recompute reads them to
-- take the mesh out of every region's list, then deletes them and the row here.
CREATE TABLE removed_meshes (
  mesh_id       INTEGER PRIMARY KEY,   -- the removed mesh's id (no longer in meshes)
  content_hash  TEXT NOT NULL          -- its content hash: the pairs to it carry its first 16 digits
);
