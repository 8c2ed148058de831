-- Schema version 10: the labels a distinction run was ranked with.
-- distinction_runs.labels: the class id of every ranked mesh when the run was computed, as
-- int64 (little-endian) per mesh in mesh-id order (the order of meshes_fingerprint; -1:
-- unclassified). With them a recompute after a relabel re-ranks only the regions whose
-- ranked lists can change (those of the classes a mesh left or joined) instead of every
-- region. NULL for runs computed before this version: their next recompute ranks all.
ALTER TABLE distinction_runs ADD COLUMN labels BLOB;
