-- Schema version 18: the random selection of a mesh's regions (and the random order of its
-- regions without a score) is seeded by the mesh's content hash, no longer by its id, which an
-- ingest assigns in the order its parallel readers finish: two stores of the same meshes now
-- select the same random regions (docs/retrieval.md "Selection"). Selections made the old way
-- are derived data and are dropped here; `distinct eval` and the next query make them again.
-- (Migrations run before foreign keys are enforced, so a set's rows go first, by hand: left
-- behind, they would join the next set given the same id.)
DELETE FROM target_set_meshes;
DELETE FROM target_sets;
DELETE FROM selections;
