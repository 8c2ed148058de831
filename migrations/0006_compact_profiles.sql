-- Schema version 6: compact distance profiles, written in key order (README "Store path").
-- A profile row held two 64-character content hashes beside its 4 bytes per point, and was
-- indexed three times (primary key, by mesh, by target); at 398 meshes x 128 points the
-- inserts cost half as long as the arithmetic that produced them. Now:
--   * the hashes are their first 16 hex digits (64 bits: a changed mesh goes unnoticed with
--     probability 2^-64 per pair; the hashes only decide whether a pair is fresh);
--   * no secondary indexes: removing a mesh deletes its pairs by the foreign keys' cascade,
--     which scans the table once per key (about 0.1 s per 100 MB; removal is rare, inserts
--     are not), and recompute writes rows in primary-key order, so every insert appends.
CREATE TABLE profiles_v6 (
  parameter_set_id  INTEGER NOT NULL REFERENCES parameter_sets(id) ON DELETE CASCADE,
  scale_index       INTEGER NOT NULL,
  mesh_id           INTEGER NOT NULL REFERENCES meshes(id) ON DELETE CASCADE,   -- a: the queries
  target_id         INTEGER NOT NULL REFERENCES meshes(id) ON DELETE CASCADE,   -- b: the mesh ranked
  mesh_hash         TEXT NOT NULL,      -- first 16 hex digits of a's content hash when computed
  target_hash       TEXT NOT NULL,      -- the same for b
  distances         BLOB NOT NULL,      -- float32 per point of a, in point_index order
  PRIMARY KEY (parameter_set_id, scale_index, mesh_id, target_id)
) WITHOUT ROWID;
INSERT INTO profiles_v6
SELECT parameter_set_id, scale_index, mesh_id, target_id, substr(mesh_hash, 1, 16), substr(target_hash, 1, 16), distances
FROM profiles ORDER BY parameter_set_id, scale_index, mesh_id, target_id;
DROP TABLE profiles;
ALTER TABLE profiles_v6 RENAME TO profiles;
