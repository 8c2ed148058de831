-- Schema version 3: distance profiles, distinction scores and vertex maps (paper Sec. 3.3-3.4).

-- For a pair of meshes (a, b) and a scale: the distance from each of a's descriptors to mesh
-- b, min over b's descriptors at that scale. With every pair stored, adding a mesh costs only
-- its own pairs, removing one drops them (cascade), and a new classification needs none.
CREATE TABLE profiles (
  parameter_set_id  INTEGER NOT NULL REFERENCES parameter_sets(id) ON DELETE CASCADE,
  scale_index       INTEGER NOT NULL,
  mesh_id           INTEGER NOT NULL REFERENCES meshes(id) ON DELETE CASCADE,   -- a: the queries
  target_id         INTEGER NOT NULL REFERENCES meshes(id) ON DELETE CASCADE,   -- b: the mesh ranked
  mesh_hash         TEXT NOT NULL,      -- content of a when computed
  target_hash       TEXT NOT NULL,      -- content of b when computed
  distances         BLOB NOT NULL,      -- float32 per point of a, in point_index order
  PRIMARY KEY (parameter_set_id, scale_index, mesh_id, target_id)
) WITHOUT ROWID;
CREATE INDEX profiles_by_target ON profiles(target_id);

-- A computed set of distinction scores: which inputs it was computed from.
CREATE TABLE distinction_runs (
  id                      INTEGER PRIMARY KEY,
  parameter_set_id        INTEGER NOT NULL REFERENCES parameter_sets(id) ON DELETE CASCADE,
  classification_id       INTEGER NOT NULL REFERENCES classifications(id) ON DELETE CASCADE,
  measure                 TEXT NOT NULL,          -- dcg | nn | ft | e
  classification_version  INTEGER NOT NULL,       -- classifications.version when computed
  meshes_fingerprint      TEXT NOT NULL,          -- 'id:content_hash,...' of the ranked meshes, by id
  sigma                   REAL NOT NULL,          -- vertex-map Gaussian width / radius_max
  computed_at             TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
  UNIQUE (parameter_set_id, classification_id, measure)
);

-- Distinction of each region at each scale; NULL where it cannot be ranked (its class has no
-- other member among the ranked meshes, or its mesh is not in the classification).
CREATE TABLE distinctions (
  run_id       INTEGER NOT NULL REFERENCES distinction_runs(id) ON DELETE CASCADE,
  region_id    INTEGER NOT NULL REFERENCES regions(id) ON DELETE CASCADE,
  scale_index  INTEGER NOT NULL,
  value        REAL,
  PRIMARY KEY (run_id, region_id, scale_index)
) WITHOUT ROWID;

-- Gaussian-weighted distinction per vertex (Sec. 3.4), per mesh and scale of a run.
CREATE TABLE vertex_maps (
  run_id       INTEGER NOT NULL REFERENCES distinction_runs(id) ON DELETE CASCADE,
  mesh_id      INTEGER NOT NULL REFERENCES meshes(id) ON DELETE CASCADE,
  scale_index  INTEGER NOT NULL,
  vertex_values BLOB NOT NULL,         -- float32 per vertex (NaN: no estimate)
  PRIMARY KEY (run_id, mesh_id, scale_index)
) WITHOUT ROWID;
