-- Schema version 8: what a query's targets need, stored once per selection (README "Queries
-- from the store"). A one-off `distinct query` used to read every region, score and
-- descriptor of the database to select each target's regions (0.6 s on the PSB subset);
-- with a target set it reads one row per target. Derived data: a set serves a query only
-- while corpus_sha256 is that of the targets now (their ids, contents and classes) and, for
-- the distinction selection, run_id is the classification's fresh exact run; otherwise the
-- query selects afresh and, when the database is writable, replaces the set.
CREATE TABLE target_sets (
  id                 INTEGER PRIMARY KEY,
  parameter_set_id   INTEGER NOT NULL REFERENCES parameter_sets(id) ON DELETE CASCADE,
  classification_id  INTEGER NOT NULL REFERENCES classifications(id) ON DELETE CASCADE,
  selection          TEXT NOT NULL,   -- method, scope and the settings the selection depends on
  corpus_sha256      TEXT NOT NULL,   -- of the targets it was made from
  run_id             INTEGER REFERENCES distinction_runs(id) ON DELETE CASCADE,  -- NULL: not by distinction
  created_at         TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
  UNIQUE (parameter_set_id, classification_id, selection)
);

-- One row per target mesh of a set: its selected regions in the order taken.
CREATE TABLE target_set_meshes (
  set_id       INTEGER NOT NULL REFERENCES target_sets(id) ON DELETE CASCADE,
  mesh_id      INTEGER NOT NULL REFERENCES meshes(id) ON DELETE CASCADE,
  regions      BLOB NOT NULL,   -- uint32 point index per selected region
  scores       BLOB NOT NULL,   -- float64 selection score per region (NaN: none)
  points       BLOB NOT NULL,   -- float32 x, y, z (/ radius_max), nx, ny, nz per region
  descriptors  BLOB NOT NULL,   -- float32, per matched scale (ascending) then region: dimension values
  norms        BLOB NOT NULL,   -- float32 squared L2 norm of each of those descriptors (same order)
  PRIMARY KEY (set_id, mesh_id)
);
CREATE INDEX target_set_meshes_by_mesh ON target_set_meshes(mesh_id);
