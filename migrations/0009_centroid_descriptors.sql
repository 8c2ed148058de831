-- Schema version 9: the meshes' centroid descriptors.
-- The Centroid baseline's global descriptor of each mesh (paper Sec. 5, Table I), for
-- `distinct eval` (the centroid row and the fusion) and fused queries: computed when first
-- needed and kept, like vertex_saliency. A row is used only while mesh_hash is the mesh's
-- content hash and descriptor its descriptor's kind, version and parameters.
CREATE TABLE centroid_descriptors (
  mesh_id     INTEGER NOT NULL REFERENCES meshes(id) ON DELETE CASCADE,
  descriptor  TEXT NOT NULL,   -- e.g. hsd v1 {"shells":32,...}
  mesh_hash   TEXT NOT NULL,   -- meshes.content_hash when computed
  value       BLOB NOT NULL,   -- float32 x the descriptor's dimension
  PRIMARY KEY (mesh_id, descriptor)
);
