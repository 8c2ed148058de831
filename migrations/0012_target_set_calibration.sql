-- Schema version 12: the other-class calibration of a target set's regions (docs/retrieval.md
-- "Calibrated distances"), so that a calibrated query reads it with the set instead of every
-- stored profile. NULL for a set made without calibration. Per matched scale (ascending), then
-- region: float32 multiplier by the nearest other-class mesh, float32 multiplier by the second
-- nearest (used when the query is that nearest mesh), uint32 index of the nearest among the
-- set's targets in mesh-id order (4294967295: none). Valid with the set: its corpus_sha256
-- covers the targets and classes, and a calibrated set records the run whose profiles it read.
ALTER TABLE target_set_meshes ADD COLUMN calibration BLOB;
