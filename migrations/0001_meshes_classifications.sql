-- Schema version 1: meshes (with their geometry, so the file is self-contained) and
-- classifications (hierarchical partitions of the meshes into classes).

CREATE TABLE meshes (
  id                INTEGER PRIMARY KEY,
  name              TEXT NOT NULL UNIQUE,     -- file stem unless given; how users refer to it
  source_path       TEXT NOT NULL,            -- where it was ingested from
  content_hash      TEXT NOT NULL,            -- SHA-256 of the vertices and triangles blobs
  format            TEXT NOT NULL,            -- obj | off | ply
  vertex_count      INTEGER NOT NULL,
  triangle_count    INTEGER NOT NULL,
  dropped_triangles INTEGER NOT NULL,         -- zero-area triangles dropped on reading
  centre_x          REAL NOT NULL,            -- area-weighted centroid
  centre_y          REAL NOT NULL,
  centre_z          REAL NOT NULL,
  radius_max        REAL NOT NULL,            -- unit of the region scales
  radius_rms        REAL NOT NULL,
  area              REAL NOT NULL,
  vertices          BLOB NOT NULL,            -- float32 x, y, z per vertex, little-endian
  triangles         BLOB NOT NULL,            -- uint32 a, b, c per triangle, little-endian
  ingested_at       TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
);
CREATE INDEX meshes_by_hash ON meshes(content_hash);

CREATE TABLE classifications (
  id          INTEGER PRIMARY KEY,
  name        TEXT NOT NULL UNIQUE,
  version     INTEGER NOT NULL DEFAULT 1,     -- bumped by every change to its classes or members
  source      TEXT,                           -- file it was imported from, if any
  created_at  TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
);

CREATE TABLE classes (
  id                 INTEGER PRIMARY KEY,
  classification_id  INTEGER NOT NULL REFERENCES classifications(id) ON DELETE CASCADE,
  name               TEXT NOT NULL,
  parent_id          INTEGER REFERENCES classes(id) ON DELETE CASCADE,  -- NULL at the root
  UNIQUE (classification_id, name)
);

CREATE TABLE memberships (
  classification_id  INTEGER NOT NULL REFERENCES classifications(id) ON DELETE CASCADE,
  mesh_id            INTEGER NOT NULL REFERENCES meshes(id) ON DELETE CASCADE,
  class_id           INTEGER NOT NULL REFERENCES classes(id) ON DELETE CASCADE,
  PRIMARY KEY (classification_id, mesh_id)
) WITHOUT ROWID;
CREATE INDEX memberships_by_class ON memberships(class_id);

-- Models a classification names that are not (yet) in the database; attached on ingest.
CREATE TABLE pending_memberships (
  classification_id  INTEGER NOT NULL REFERENCES classifications(id) ON DELETE CASCADE,
  model_name         TEXT NOT NULL,
  class_id           INTEGER NOT NULL REFERENCES classes(id) ON DELETE CASCADE,
  PRIMARY KEY (classification_id, model_name)
) WITHOUT ROWID;
