-- Schema version 7 (retrieval): mesh saliency per vertex (Lee, Varshney, Jacobs 2005), the score of the
-- "saliency" region selection of `distinct eval` / `distinct query` (README "Retrieval").
-- Computed once per mesh content (engine/retrieval/saliency.cpp) and kept; a row whose
-- mesh_hash is not the mesh's content hash is stale and recomputed when next needed.
CREATE TABLE vertex_saliency (
  mesh_id        INTEGER PRIMARY KEY REFERENCES meshes(id) ON DELETE CASCADE,
  mesh_hash      TEXT NOT NULL,   -- meshes.content_hash when computed
  vertex_values  BLOB NOT NULL    -- float32 per vertex, in the stored vertex order
);

-- The regions that represent each target mesh in retrieval (paper Sec. 5), as `distinct eval`
-- selected them from the stored scores (the paper's protocol), one set per run, method,
-- scope and settings, so SQL can show them (views selection_status, selected_regions). A set
-- is fresh while its run is fresh and was not recomputed since, and its meshes unchanged.
CREATE TABLE selections (
  run_id           INTEGER NOT NULL REFERENCES distinction_runs(id) ON DELETE CASCADE,
  method           TEXT NOT NULL,    -- distinction | random | likelihood | saliency
  scope            TEXT NOT NULL,    -- "scale 1" (K = 1: that scale's scores), "all scales" (K >= 2: mean) or "best scale"
  settings         TEXT NOT NULL,    -- {"spacing":..,"max_regions":..,"seed":..}
  run_computed_at  TEXT NOT NULL,    -- the run's computed_at when selected
  mesh_id          INTEGER NOT NULL REFERENCES meshes(id) ON DELETE CASCADE,
  mesh_hash        TEXT NOT NULL,    -- the mesh's content hash when selected
  rank             INTEGER NOT NULL, -- 0: taken first
  region_id        INTEGER NOT NULL REFERENCES regions(id) ON DELETE CASCADE,
  PRIMARY KEY (run_id, method, scope, settings, mesh_id, rank)
) WITHOUT ROWID;
CREATE INDEX selections_by_mesh ON selections(mesh_id);
CREATE INDEX selections_by_region ON selections(region_id);
