-- Schema version 7: mesh saliency per vertex (Lee, Varshney, Jacobs 2005), the score of the
-- "saliency" region selection of `distinct eval` / `distinct query` (README "Retrieval").
-- Computed once per mesh content (engine/retrieval/saliency.cpp) and kept; a row whose
-- mesh_hash is not the mesh's content hash is stale and recomputed when next needed.
CREATE TABLE vertex_saliency (
  mesh_id        INTEGER PRIMARY KEY REFERENCES meshes(id) ON DELETE CASCADE,
  mesh_hash      TEXT NOT NULL,   -- meshes.content_hash when computed
  vertex_values  BLOB NOT NULL    -- float32 per vertex, in the stored vertex order
);
