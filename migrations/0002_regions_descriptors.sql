-- Schema version 2: descriptor parameter sets, sampled regions and their descriptors, and
-- the bookkeeping that says what each was computed from (for invalidation).

CREATE TABLE parameter_sets (
  id          INTEGER PRIMARY KEY,
  kind        TEXT NOT NULL,                  -- descriptor kind, e.g. hsd
  version     INTEGER NOT NULL,               -- descriptor implementation version
  parameters  TEXT NOT NULL,                  -- canonical JSON of the descriptor's parameters
  dimension   INTEGER NOT NULL,               -- floats per descriptor
  points      INTEGER NOT NULL,               -- region centres per mesh
  seed        INTEGER NOT NULL,               -- sampling seed
  scales      TEXT NOT NULL,                  -- JSON array of region radii / radius_max
  created_at  TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
  UNIQUE (kind, version, parameters, points, seed, scales)
);

CREATE TABLE regions (
  id                INTEGER PRIMARY KEY,
  mesh_id           INTEGER NOT NULL REFERENCES meshes(id) ON DELETE CASCADE,
  parameter_set_id  INTEGER NOT NULL REFERENCES parameter_sets(id) ON DELETE CASCADE,
  point_index       INTEGER NOT NULL,         -- 0 .. points-1
  x REAL NOT NULL, y REAL NOT NULL, z REAL NOT NULL,     -- centre on the surface
  nx REAL NOT NULL, ny REAL NOT NULL, nz REAL NOT NULL,  -- unit normal there
  UNIQUE (mesh_id, parameter_set_id, point_index)
);

CREATE TABLE descriptors (
  region_id    INTEGER NOT NULL REFERENCES regions(id) ON DELETE CASCADE,
  scale_index  INTEGER NOT NULL,              -- index into the parameter set's scales
  value        BLOB NOT NULL,                 -- dimension x float32, little-endian
  PRIMARY KEY (region_id, scale_index)
) WITHOUT ROWID;

-- One row per (mesh, parameter set) whose regions and descriptors are stored: the mesh
-- content they were computed from. Descriptors are fresh iff mesh_hash = meshes.content_hash.
CREATE TABLE descriptor_runs (
  mesh_id           INTEGER NOT NULL REFERENCES meshes(id) ON DELETE CASCADE,
  parameter_set_id  INTEGER NOT NULL REFERENCES parameter_sets(id) ON DELETE CASCADE,
  mesh_hash         TEXT NOT NULL,
  seconds           REAL NOT NULL,            -- compute time
  computed_at       TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
  PRIMARY KEY (mesh_id, parameter_set_id)
) WITHOUT ROWID;
