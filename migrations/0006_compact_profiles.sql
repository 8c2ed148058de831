-- Schema version 6: compact distance profiles, written in key order (README "Store path").
-- A profile row held two 64-character content hashes beside its 4 bytes per point, and was
-- indexed three times (primary key, by mesh, by target); at 398 meshes x 128 points the
-- inserts cost half as long as the arithmetic that produced them. Now:
--   * the hashes are their first 16 hex digits (64 bits: a changed mesh goes unnoticed with
--     probability 2^-64 per pair; the hashes only decide whether a pair is fresh);
--   * no secondary indexes, and so no foreign keys on the mesh columns (a cascade without an
--     index scans the whole table, twice per removed mesh): removing a mesh deletes its
--     pairs itself, by primary-key lookups (store/database.cpp, Database::remove), and
--     recompute ignores rows of meshes it does not rank. Recompute writes rows in
--     primary-key order, so every insert appends.
CREATE TABLE profiles_v6 (
  parameter_set_id  INTEGER NOT NULL REFERENCES parameter_sets(id) ON DELETE CASCADE,
  scale_index       INTEGER NOT NULL,
  mesh_id           INTEGER NOT NULL,   -- a: the queries (meshes.id)
  target_id         INTEGER NOT NULL,   -- b: the mesh ranked (meshes.id)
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
