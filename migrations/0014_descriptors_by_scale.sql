-- Schema version 14: descriptors stored scale by scale. The key was (region, scale): the four
-- scales of a region side by side, so reading one scale of every region (what recompute, eval
-- and the SQL functions load) touched every page of the table, four times per recompute.
-- Keyed (scale, region), a scale is one contiguous range: measured on SHREC07 (398 meshes,
-- 104 MB per scale), a scan of one scale 0.12-0.16 s -> 0.04 s (docs/measurements.md
-- "Incremental steps"). A region's rows are found by the index on region_id, which the
-- cascade from regions needs too.
-- The trigger reading descriptors is dropped and made again around the rebuild (views are
-- dropped before migrations and made again after them: schema.cpp).
DROP TRIGGER regions_keep_indexed_descriptors;
CREATE TABLE descriptors_v14 (
  region_id    INTEGER NOT NULL REFERENCES regions(id) ON DELETE CASCADE,
  scale_index  INTEGER NOT NULL,              -- index into the parameter set's scales
  value        BLOB NOT NULL,                 -- dimension x float32, little-endian
  PRIMARY KEY (scale_index, region_id)
) WITHOUT ROWID;
INSERT INTO descriptors_v14 (region_id, scale_index, value)
SELECT region_id, scale_index, value FROM descriptors ORDER BY scale_index, region_id;
DROP TABLE descriptors;
ALTER TABLE descriptors_v14 RENAME TO descriptors;
CREATE INDEX descriptors_by_region ON descriptors(region_id);
CREATE TRIGGER regions_keep_indexed_descriptors BEFORE DELETE ON regions
BEGIN
  INSERT INTO ann_removed_points (parameter_set_id, scale_index, region_id, value)
  SELECT OLD.parameter_set_id, d.scale_index, OLD.id, d.value FROM descriptors d
  JOIN ann_indexes a ON a.parameter_set_id = OLD.parameter_set_id AND a.scale_index = d.scale_index
  WHERE d.region_id = OLD.id;
END;
