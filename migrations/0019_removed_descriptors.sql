-- Schema version 19: a removed mesh's descriptors, kept until the next exact recompute as its
-- profile pairs are (removed_meshes, migration 0013). A recompute without stored profiles
-- (docs/scale.md "Exact without profiles") computes the removed mesh's distance to every
-- region from them and re-scores each region from its kept class-mate ranks, instead of
-- counting every region again. Deleted with the mesh's removed_meshes row.
CREATE TABLE removed_descriptors (
  mesh_id           INTEGER NOT NULL REFERENCES removed_meshes(mesh_id) ON DELETE CASCADE,
  parameter_set_id  INTEGER NOT NULL REFERENCES parameter_sets(id) ON DELETE CASCADE,
  scale_index       INTEGER NOT NULL,
  point_index       INTEGER NOT NULL,
  value             BLOB NOT NULL,               -- dimension x float32, little-endian
  PRIMARY KEY (mesh_id, parameter_set_id, scale_index, point_index)
) WITHOUT ROWID;
