-- Schema version 17: what a learned descriptor map was learned from (distinct/projection.h
-- Projection::trained_on; docs/retrieval.md "A metric learned on the database itself"): the
-- content hashes of the meshes whose class labels shaped it, as its file (format 2) names
-- them. A map without rows here has unknown provenance (a format-1 file, or a store made
-- before this version). `distinct eval` counts its queries among them: a query the map was
-- learned on is ranked by a metric that knew its class.
CREATE TABLE projection_training (
  projection    TEXT NOT NULL REFERENCES projections(id) ON DELETE CASCADE,
  content_hash  TEXT NOT NULL,
  PRIMARY KEY (projection, content_hash)
) WITHOUT ROWID;
