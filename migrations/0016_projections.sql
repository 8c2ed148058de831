-- Schema version 16: learned descriptor maps (distinct/projection.h, docs/retrieval.md
-- "A learned metric"). A parameter set whose descriptor applies one names it in its
-- parameters ("projection":"<id>"); the map is kept here so that a query of a new mesh, the
-- centroid descriptors and every later ingest describe with the same numbers.
--   id: SHA-256 (hex) of the dimensions (two uint64, little-endian) and the matrix bytes
--   value: input x output float32, little-endian, row-major
CREATE TABLE projections (
  id          TEXT PRIMARY KEY,
  input       INTEGER NOT NULL CHECK (input >= 1),
  output      INTEGER NOT NULL CHECK (output >= 1 AND output <= input),
  value       BLOB NOT NULL CHECK (length(value) = 4 * input * output),
  created_at  TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))
) WITHOUT ROWID;
