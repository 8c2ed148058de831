-- Schema version 11: the neighbour lists of approximate distinction, so that its incremental
-- steps cost what they change without profiles (README "Approximate distinction").
-- One row per mesh, scale and search setting: the `neighbors` nearest index points of each of
-- the mesh's regions as FLANN found them in the index build `index_sha256` when the index
-- held `index_points` points. Points added to the index later are merged into the lists;
-- a list holding a point removed since is searched again; an index rebuild drops the lists
-- of the old build. Lists do not depend on the classification: every approximate run of the
-- parameter set, scale and setting shares them (a relabel searches nothing).
CREATE TABLE ann_neighbor_lists (
  parameter_set_id  INTEGER NOT NULL REFERENCES parameter_sets(id) ON DELETE CASCADE,
  scale_index       INTEGER NOT NULL,
  search            TEXT NOT NULL,      -- 'checks=1024 neighbors=256'
  mesh_id           INTEGER NOT NULL REFERENCES meshes(id) ON DELETE CASCADE,
  content_hash      TEXT NOT NULL,      -- the mesh's, when its lists were searched
  index_sha256      TEXT NOT NULL,      -- ann_indexes.index_sha256 of the build searched
  index_points      INTEGER NOT NULL,   -- points the index held then (later ones are merged in)
  lists             BLOB NOT NULL,      -- int32 (little-endian) index point per region x neighbour, nearest
                                        -- first, regions in point order; -1 past the end of a short list
  PRIMARY KEY (parameter_set_id, scale_index, search, mesh_id)
) WITHOUT ROWID;
-- Removing a mesh cascades by mesh_id.
CREATE INDEX ann_neighbor_lists_by_mesh ON ann_neighbor_lists(mesh_id);

-- A removed point of an index's tree is still visited by FLANN's search (and dropped from its
-- results), so that removing points changes only the lists that held them; the search needs
-- its vector as the tree was built. When a region goes, its descriptors of every scale with an
-- index are kept here until the index is next rebuilt. `point` is the index point the region
-- was: NULL until the next update of that index finds it (the region id alone would not do:
-- SQLite may give a later region the same id).
CREATE TABLE ann_removed_points (
  id                INTEGER PRIMARY KEY,
  parameter_set_id  INTEGER NOT NULL REFERENCES parameter_sets(id) ON DELETE CASCADE,
  scale_index       INTEGER NOT NULL,
  region_id         INTEGER NOT NULL,   -- the removed region (no reference: it is gone)
  point             INTEGER,            -- its index point, once found
  value             BLOB NOT NULL       -- its descriptor, as in descriptors.value
);
CREATE INDEX ann_removed_points_by_index ON ann_removed_points(parameter_set_id, scale_index);
CREATE TRIGGER regions_keep_indexed_descriptors BEFORE DELETE ON regions
BEGIN
  INSERT INTO ann_removed_points (parameter_set_id, scale_index, region_id, value)
  SELECT OLD.parameter_set_id, d.scale_index, OLD.id, d.value FROM descriptors d
  JOIN ann_indexes a ON a.parameter_set_id = OLD.parameter_set_id AND a.scale_index = d.scale_index
  WHERE d.region_id = OLD.id;
END;
