-- Named statements used by the engine (engine/store/). Each starts at a "-- name: NAME" line.

-- name: mesh_by_name
SELECT id, content_hash FROM meshes WHERE name = ?1;

-- name: mesh_by_hash
SELECT name FROM meshes WHERE content_hash = ?1 LIMIT 1;

-- name: descriptor_run_fresh
SELECT 1 FROM descriptor_runs dr JOIN meshes m ON m.id = dr.mesh_id
WHERE dr.mesh_id = ?1 AND dr.parameter_set_id = ?2 AND dr.mesh_hash = m.content_hash;

-- name: all_mesh_hashes
SELECT name, content_hash FROM meshes;

-- name: insert_mesh
INSERT INTO meshes (name, source_path, content_hash, format, vertex_count, triangle_count,
                    dropped_triangles, centre_x, centre_y, centre_z, radius_max, radius_rms, area,
                    vertices, triangles)
VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15);

-- name: update_mesh
UPDATE meshes SET source_path = ?2, content_hash = ?3, format = ?4, vertex_count = ?5,
  triangle_count = ?6, dropped_triangles = ?7, centre_x = ?8, centre_y = ?9, centre_z = ?10,
  radius_max = ?11, radius_rms = ?12, area = ?13, vertices = ?14, triangles = ?15,
  ingested_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now')
WHERE id = ?1;

-- name: fresh_runs
SELECT m.name FROM descriptor_runs dr JOIN meshes m ON m.id = dr.mesh_id
WHERE dr.parameter_set_id = ?1 AND dr.mesh_hash = m.content_hash;

-- name: delete_mesh
DELETE FROM meshes WHERE id = ?1;

-- name: list_meshes
SELECT m.id, m.name, m.source_path, m.format, m.vertex_count, m.triangle_count,
       m.dropped_triangles, m.radius_max, m.content_hash,
       (SELECT count(*) FROM regions r WHERE r.mesh_id = m.id) AS regions
FROM meshes m ORDER BY m.name;

-- name: parameter_set_id
SELECT id FROM parameter_sets
WHERE kind = ?1 AND version = ?2 AND parameters = ?3 AND points = ?4 AND seed = ?5 AND scales = ?6;

-- name: insert_parameter_set
INSERT INTO parameter_sets (kind, version, parameters, dimension, points, seed, scales)
VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7);

-- name: insert_projection
INSERT OR IGNORE INTO projections (id, input, output, value) VALUES (?1, ?2, ?3, ?4);

-- name: projection_by_id
SELECT input, output, value FROM projections WHERE id = ?1;

-- name: insert_projection_training
INSERT OR IGNORE INTO projection_training (projection, content_hash) VALUES (?1, ?2);

-- name: projection_training_of
SELECT content_hash FROM projection_training WHERE projection = ?1 ORDER BY content_hash;

-- name: list_parameter_sets
SELECT ps.id, ps.kind, ps.version, ps.parameters, ps.dimension, ps.points, ps.seed, ps.scales,
       (SELECT count(*) FROM descriptor_runs dr WHERE dr.parameter_set_id = ps.id) AS meshes
FROM parameter_sets ps ORDER BY ps.id;

-- name: delete_regions
DELETE FROM regions WHERE mesh_id = ?1 AND parameter_set_id = ?2;

-- name: insert_region
INSERT INTO regions (mesh_id, parameter_set_id, point_index, x, y, z, nx, ny, nz)
VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9);

-- name: insert_descriptor
INSERT INTO descriptors (region_id, scale_index, value) VALUES (?1, ?2, ?3);

-- name: upsert_descriptor_run
INSERT INTO descriptor_runs (mesh_id, parameter_set_id, mesh_hash, seconds) VALUES (?1, ?2, ?3, ?4)
ON CONFLICT (mesh_id, parameter_set_id) DO UPDATE
SET mesh_hash = excluded.mesh_hash, seconds = excluded.seconds, computed_at = excluded.computed_at;

-- name: classification_by_name
SELECT id, version FROM classifications WHERE name = ?1;

-- name: insert_classification
INSERT INTO classifications (name, source) VALUES (?1, ?2);

-- name: replace_classification_contents
DELETE FROM classes WHERE classification_id = ?1;

-- name: bump_classification
UPDATE classifications SET version = version + 1, source = coalesce(?2, source) WHERE id = ?1;

-- name: class_by_name
SELECT id FROM classes WHERE classification_id = ?1 AND name = ?2;

-- name: insert_class
INSERT INTO classes (classification_id, name, parent_id) VALUES (?1, ?2, ?3);

-- name: set_membership
INSERT INTO memberships (classification_id, mesh_id, class_id) VALUES (?1, ?2, ?3)
ON CONFLICT (classification_id, mesh_id) DO UPDATE SET class_id = excluded.class_id;

-- name: set_pending
INSERT INTO pending_memberships (classification_id, model_name, class_id) VALUES (?1, ?2, ?3)
ON CONFLICT (classification_id, model_name) DO UPDATE SET class_id = excluded.class_id;

-- name: pending_for_mesh
SELECT classification_id, class_id FROM pending_memberships WHERE model_name = ?1;

-- name: clear_pending_for_mesh
DELETE FROM pending_memberships WHERE model_name = ?1;

-- name: bump_classifications_of_mesh
UPDATE classifications SET version = version + 1
WHERE id IN (SELECT classification_id FROM memberships WHERE mesh_id = ?1);

-- name: list_classes
SELECT cf.name, c.name, p.name,
       (SELECT count(*) FROM memberships ms WHERE ms.class_id = c.id) AS members
FROM classes c
JOIN classifications cf ON cf.id = c.classification_id
LEFT JOIN classes p ON p.id = c.parent_id
WHERE ?1 IS NULL OR cf.name = ?1
ORDER BY cf.name, c.id;

-- name: list_classifications
SELECT classification, version, source, classes, members, pending FROM classification_summary
ORDER BY classification;

-- name: stale_summary
SELECT parameter_set_id, reason, count(*) FROM stale_descriptors GROUP BY parameter_set_id, reason
ORDER BY parameter_set_id, reason;

-- name: stale_list
SELECT mesh, parameter_set_id, reason FROM stale_descriptors ORDER BY parameter_set_id, mesh LIMIT ?1;

-- name: counts
SELECT (SELECT count(*) FROM meshes), (SELECT count(*) FROM regions),
       (SELECT count(*) FROM descriptors), (SELECT count(*) FROM classifications),
       (SELECT coalesce(sum(dropped_triangles), 0) FROM meshes);

-- Reads and writes of the distinction stages (engine/store/tables.cpp, read.cpp).

-- name: parameter_set_ids
SELECT id, points, dimension FROM parameter_sets ORDER BY id;

-- name: parameter_set_scales
SELECT j.value FROM parameter_sets p, json_each(p.scales) j WHERE p.id = ?1 ORDER BY j.key;

-- name: classification_ids
SELECT id, name, version FROM classifications ORDER BY id;

-- name: ranked_meshes
SELECT m.id, m.content_hash, m.radius_max FROM descriptor_runs dr JOIN meshes m ON m.id = dr.mesh_id
WHERE dr.parameter_set_id = ?1 AND dr.mesh_hash = m.content_hash ORDER BY m.id;

-- name: memberships_of
SELECT mesh_id, class_id FROM memberships WHERE classification_id = ?1;

-- name: scale_descriptors
-- One scan of the table (no lookup per row: joining regions per row took 5x as long); rows of
-- other parameter sets are skipped by the caller, which knows its regions' ids (read_regions).
SELECT region_id, value FROM descriptors WHERE scale_index = ?1;

-- name: scale_descriptors_between
-- One range of region ids of one scale, in key order (an incremental recompute streams a
-- scale in blocks of whole meshes, read by several connections at once).
SELECT region_id, value FROM descriptors WHERE scale_index = ?1 AND region_id BETWEEN ?2 AND ?3 ORDER BY region_id;

-- name: regions_of_set
SELECT id, mesh_id, point_index, x, y, z, nx, ny, nz FROM regions WHERE parameter_set_id = ?1;

-- name: mesh_geometry
SELECT vertices, CASE WHEN ?2 THEN triangles END FROM meshes WHERE id = ?1;

-- name: profiles_of_scale
SELECT mesh_id, target_id, distances, mesh_hash, target_hash FROM profiles WHERE parameter_set_id = ?1 AND scale_index = ?2;

-- One mesh's stored profile rows (a primary-key range): a relabel re-ranks a few meshes' rows.
-- name: profiles_of_mesh
SELECT target_id, distances, mesh_hash, target_hash FROM profiles
WHERE parameter_set_id = ?1 AND scale_index = ?2 AND mesh_id = ?3;

-- A plain INSERT after deleting the old row, not INSERT OR REPLACE: with foreign keys on, a
-- REPLACE needs a statement journal, which copied a 16 KB page per row and tripled the cost.
-- name: put_profile
INSERT INTO profiles (parameter_set_id, scale_index, mesh_id, target_id, mesh_hash, target_hash, distances)
VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7);

-- name: delete_profile
DELETE FROM profiles WHERE parameter_set_id = ?1 AND scale_index = ?2 AND mesh_id = ?3 AND target_id = ?4;

-- name: delete_mesh_profiles
DELETE FROM profiles WHERE parameter_set_id = ?1 AND scale_index = ?2 AND mesh_id = ?3;

-- A removed mesh's own pairs, by primary-key lookups (profiles has no index on its mesh
-- columns; written so that the plan is SEARCH ... USING PRIMARY KEY, which a row-value IN over
-- all four columns is not). The other meshes' pairs to it: forget_removed_profiles.
-- name: delete_profiles_from_mesh
DELETE FROM profiles WHERE (parameter_set_id, scale_index) IN (SELECT ps.id, s.key FROM parameter_sets ps, json_each(ps.scales) s)
  AND mesh_id = ?1;

-- name: find_run
SELECT id, classification_version, meshes_fingerprint, sigma, method, neighbors, labels FROM distinction_runs
WHERE parameter_set_id = ?1 AND classification_id = ?2 AND measure = ?3 AND method = ?4 AND neighbors = ?5;

-- name: runs_of
SELECT run.id, st.classification, run.measure, run.method, run.neighbors, run.computed_at, st.state, run.sigma
FROM distinction_runs run JOIN distinction_status st ON st.run_id = run.id
WHERE run.parameter_set_id = ?1 AND run.classification_id = ?2 AND run.measure = ?3
ORDER BY run.computed_at DESC, run.id DESC;

-- name: insert_run
INSERT INTO distinction_runs (parameter_set_id, classification_id, measure, classification_version,
                              meshes_fingerprint, sigma, method, neighbors, labels)
VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?10);

-- name: update_run
UPDATE distinction_runs SET classification_version = ?4, meshes_fingerprint = ?5, sigma = ?6, labels = ?10,
  computed_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now')
WHERE id = ?9;

-- A fresh run of an earlier schema gets the labels it was ranked with (they are the current ones).
-- name: set_run_labels
UPDATE distinction_runs SET labels = ?2 WHERE id = ?1 AND labels IS NULL;

-- name: run_score_count
SELECT count(*) FROM distinctions WHERE run_id = ?1;

-- name: profiles_exist
SELECT EXISTS (SELECT 1 FROM profiles WHERE parameter_set_id = ?1 AND scale_index = ?2);

-- An exact run over its profile budget keeps none (docs/scale.md): those a run stored before go.
-- name: drop_scale_profiles
DELETE FROM profiles WHERE parameter_set_id = ?1 AND scale_index = ?2;

-- Blobs whose size does not match what their row says they hold (`distinct status --deep`):
-- the count of such rows and the first of them.
-- name: deep_mesh_blobs
SELECT count(*), min(name) FROM meshes
WHERE length(vertices) != 12 * vertex_count OR length(triangles) != 12 * triangle_count;

-- name: deep_descriptor_blobs
SELECT count(*), min(r.id) FROM descriptors d JOIN regions r ON r.id = d.region_id
JOIN parameter_sets p ON p.id = r.parameter_set_id WHERE length(d.value) != 4 * p.dimension;

-- name: deep_missing_descriptors
SELECT count(*), min(id) FROM (
  SELECT r.id FROM regions r JOIN parameter_sets p ON p.id = r.parameter_set_id
  WHERE (SELECT count(*) FROM descriptors d WHERE d.region_id = r.id) NOT IN (0, json_array_length(p.scales)));

-- name: deep_profile_blobs
SELECT count(*), min(f.mesh_id) FROM profiles f JOIN parameter_sets p ON p.id = f.parameter_set_id
WHERE length(f.distances) != 4 * p.points;

-- name: deep_vertex_map_blobs
SELECT count(*), min(m.name) FROM vertex_maps v JOIN meshes m ON m.id = v.mesh_id
WHERE length(v.vertex_values) != 4 * m.vertex_count;

-- name: deep_ann_blobs
SELECT count(*), min(scale_index) FROM ann_indexes WHERE length(slots) % 8 != 0 OR length(slots) = 0;

-- name: drop_run_scale_scores
DELETE FROM distinctions WHERE run_id = ?1 AND scale_index NOT IN (SELECT value FROM json_each(?2));

-- name: drop_run_scale_maps
DELETE FROM vertex_maps WHERE run_id = ?1 AND (NOT ?3 OR scale_index NOT IN (SELECT value FROM json_each(?2)));

-- name: run_scores
SELECT region_id, scale_index, value FROM distinctions WHERE run_id = ?1;

-- name: delete_run_score
DELETE FROM distinctions WHERE run_id = ?1 AND region_id = ?2 AND scale_index = ?3;

-- name: insert_score
INSERT INTO distinctions (run_id, region_id, scale_index, value) VALUES (?1, ?2, ?3, ?4);

-- name: update_score
UPDATE distinctions SET value = ?4 WHERE run_id = ?1 AND region_id = ?2 AND scale_index = ?3;

-- name: run_map_meshes
SELECT mesh_id, scale_index FROM vertex_maps WHERE run_id = ?1;

-- name: delete_run_maps_of_mesh
DELETE FROM vertex_maps WHERE run_id = ?1 AND mesh_id = ?2;

-- (Delete, then a plain INSERT: see put_profile.)
-- name: delete_vertex_map
DELETE FROM vertex_maps WHERE run_id = ?1 AND mesh_id = ?2 AND scale_index = ?3;

-- name: put_vertex_map
INSERT INTO vertex_maps (run_id, mesh_id, scale_index, vertex_values) VALUES (?1, ?2, ?3, ?4);

-- name: mesh_record_by_name
SELECT id, name, centre_x, centre_y, centre_z, radius_max, radius_rms, area FROM meshes WHERE name = ?1;

-- name: mesh_record_by_id
SELECT id, name, centre_x, centre_y, centre_z, radius_max, radius_rms, area FROM meshes WHERE id = ?1;

-- name: regions_of_mesh
SELECT id, point_index, x, y, z, nx, ny, nz FROM regions WHERE mesh_id = ?1 AND parameter_set_id = ?2
ORDER BY point_index;

-- name: descriptor_freshness
SELECT dr.mesh_hash = m.content_hash FROM meshes m
LEFT JOIN descriptor_runs dr ON dr.mesh_id = m.id AND dr.parameter_set_id = ?2 WHERE m.id = ?1;

-- name: descriptors_of_mesh
SELECT r.point_index, d.scale_index, d.value FROM regions r JOIN descriptors d ON d.region_id = r.id
WHERE r.mesh_id = ?1 AND r.parameter_set_id = ?2;

-- name: scores_of_mesh
SELECT r.point_index, d.value FROM regions r JOIN distinctions d ON d.region_id = r.id
WHERE r.mesh_id = ?1 AND r.parameter_set_id = ?2 AND d.run_id = ?3 AND d.scale_index = ?4;

-- name: scores_of_run_scale
SELECT value FROM distinctions WHERE run_id = ?1 AND scale_index = ?2 AND value IS NOT NULL;

-- name: vertex_map_of
SELECT vertex_values FROM vertex_maps WHERE run_id = ?1 AND mesh_id = ?2 AND scale_index = ?3;

-- name: parameter_sets_sampling
SELECT id, points, seed FROM parameter_sets ORDER BY id;

-- name: mesh_names
SELECT id, name FROM meshes;

-- name: clear_pending_of_classification
DELETE FROM pending_memberships WHERE classification_id = ?1;

-- name: list_distinction_runs
SELECT classification, parameter_set_id, measure, computed_at, state, method, neighbors
FROM distinction_status ORDER BY run_id;

-- name: ann_index
SELECT algorithm, flann_version, dimension, slots, built_points, index_data, index_sha256 FROM ann_indexes
WHERE parameter_set_id = ?1 AND scale_index = ?2;

-- name: put_ann_index
INSERT INTO ann_indexes (parameter_set_id, scale_index, algorithm, flann_version, dimension, slots, built_points,
                         index_data, index_sha256)
VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9)
ON CONFLICT (parameter_set_id, scale_index) DO UPDATE SET algorithm = excluded.algorithm,
  flann_version = excluded.flann_version, dimension = excluded.dimension, slots = excluded.slots,
  built_points = excluded.built_points, index_data = excluded.index_data, index_sha256 = excluded.index_sha256,
  updated_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now');

-- Retrieval (engine/store/corpus.cpp, evaluate.cpp, query.cpp).
-- name: class_members_of
SELECT ms.mesh_id, c.id, c.name FROM memberships ms JOIN classes c ON c.id = ms.class_id
WHERE ms.classification_id = ?1;

-- name: parameter_set_record
SELECT kind, parameters, points, seed FROM parameter_sets WHERE id = ?1;

-- name: region_descriptors
SELECT scale_index, value FROM descriptors WHERE region_id = ?1;

-- name: mesh_content_hash
SELECT content_hash FROM meshes WHERE id = ?1;

-- name: saliency_of
SELECT mesh_hash, vertex_values FROM vertex_saliency WHERE mesh_id = ?1;

-- name: delete_saliency
DELETE FROM vertex_saliency WHERE mesh_id = ?1;

-- name: put_saliency
INSERT INTO vertex_saliency (mesh_id, mesh_hash, vertex_values) VALUES (?1, ?2, ?3);

-- name: delete_selection_set
DELETE FROM selections WHERE run_id = ?1 AND method = ?2 AND scope = ?3 AND settings = ?4;

-- name: put_selection
INSERT INTO selections (run_id, method, scope, settings, run_computed_at, mesh_id, mesh_hash, rank, region_id)
VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9);

-- name: target_set_of
SELECT id, corpus_sha256, run_id FROM target_sets WHERE parameter_set_id = ?1 AND classification_id = ?2 AND selection = ?3;

-- name: target_set_meshes_of
SELECT mesh_id, regions, scores, points, descriptors, norms, calibration FROM target_set_meshes WHERE set_id = ?1 ORDER BY mesh_id;

-- name: delete_target_set
DELETE FROM target_sets WHERE parameter_set_id = ?1 AND classification_id = ?2 AND selection = ?3;

-- Rows of a set deleted without the cascade (foreign keys off, e.g. by the sqlite3 shell): a new
-- set may take the old id, and they would collide with its rows.
-- name: delete_orphan_target_set_meshes
DELETE FROM target_set_meshes WHERE set_id NOT IN (SELECT id FROM target_sets);

-- name: put_target_set
INSERT INTO target_sets (parameter_set_id, classification_id, selection, corpus_sha256, run_id) VALUES (?1, ?2, ?3, ?4, ?5);

-- name: evict_target_sets
DELETE FROM target_sets WHERE parameter_set_id = ?1 AND classification_id = ?2 AND id NOT IN
  (SELECT id FROM target_sets WHERE parameter_set_id = ?1 AND classification_id = ?2 ORDER BY id DESC LIMIT ?3);

-- name: put_target_set_mesh
INSERT INTO target_set_meshes (set_id, mesh_id, regions, scores, points, descriptors, norms, calibration) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8);

-- name: centroid_descriptor_of
SELECT mesh_hash, value FROM centroid_descriptors WHERE mesh_id = ?1 AND descriptor = ?2;

-- name: put_centroid_descriptor
INSERT INTO centroid_descriptors (mesh_id, descriptor, mesh_hash, value) VALUES (?1, ?2, ?3, ?4)
ON CONFLICT (mesh_id, descriptor) DO UPDATE SET mesh_hash = excluded.mesh_hash, value = excluded.value;

-- name: list_target_sets
SELECT c.name, t.selection, t.created_at, count(m.mesh_id),
  coalesce(sum(length(m.regions) + length(m.scores) + length(m.points) + length(m.descriptors) + length(m.norms) + coalesce(length(m.calibration), 0)), 0)
FROM target_sets t JOIN classifications c ON c.id = t.classification_id LEFT JOIN target_set_meshes m ON m.set_id = t.id
GROUP BY t.id ORDER BY t.id;

-- name: list_selections
SELECT classification, method, scope, settings, meshes, regions, state FROM selection_status ORDER BY run_id, method, scope;

-- name: classification_contents_classes
SELECT c.name, coalesce(p.name, '') FROM classes c LEFT JOIN classes p ON p.id = c.parent_id
WHERE c.classification_id = ?1;

-- name: classification_contents_members
SELECT m.mesh_id, c.name FROM memberships m JOIN classes c ON c.id = m.class_id WHERE m.classification_id = ?1;

-- name: classification_contents_pending
SELECT m.model_name, c.name FROM pending_memberships m JOIN classes c ON c.id = m.class_id
WHERE m.classification_id = ?1;

-- name: membership_class
SELECT class_id FROM memberships WHERE classification_id = ?1 AND mesh_id = ?2;

-- name: quick_check
PRAGMA quick_check(10);

-- Approximate distinction's neighbour lists (engine/store/ann_store.cpp).
-- name: neighbor_lists
SELECT mesh_id, content_hash, index_sha256, index_points, lists FROM ann_neighbor_lists
WHERE parameter_set_id = ?1 AND scale_index = ?2 AND search = ?3;

-- name: put_neighbor_lists
INSERT INTO ann_neighbor_lists (parameter_set_id, scale_index, search, mesh_id, content_hash, index_sha256, index_points, lists)
VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)
ON CONFLICT (parameter_set_id, scale_index, search, mesh_id) DO UPDATE SET content_hash = excluded.content_hash,
  index_sha256 = excluded.index_sha256, index_points = excluded.index_points, lists = excluded.lists;

-- name: drop_neighbor_lists_of_other_builds
DELETE FROM ann_neighbor_lists WHERE parameter_set_id = ?1 AND scale_index = ?2 AND index_sha256 <> ?3;

-- name: drop_neighbor_lists_of_mesh
DELETE FROM ann_neighbor_lists WHERE parameter_set_id = ?1 AND scale_index = ?2 AND search = ?3 AND mesh_id = ?4;

-- name: ann_removed_points
SELECT id, region_id, point, value FROM ann_removed_points WHERE parameter_set_id = ?1 AND scale_index = ?2;

-- name: set_ann_removed_point
UPDATE ann_removed_points SET point = ?2 WHERE id = ?1;

-- name: drop_ann_removed_point
DELETE FROM ann_removed_points WHERE id = ?1;

-- name: drop_ann_removed_points
DELETE FROM ann_removed_points WHERE parameter_set_id = ?1 AND scale_index = ?2;

-- name: run_ranks_of
SELECT k.mesh_id, k.keys, r.ranks FROM run_mate_keys k JOIN run_ranks r ON r.run_id = k.run_id AND r.mesh_id = k.mesh_id
WHERE k.run_id = ?1;

-- name: put_run_mate_keys
INSERT OR REPLACE INTO run_mate_keys (run_id, mesh_id, keys) VALUES (?1, ?2, ?3);

-- name: put_run_ranks
INSERT OR REPLACE INTO run_ranks (run_id, mesh_id, ranks) VALUES (?1, ?2, ?3);

-- name: delete_run_ranks
DELETE FROM run_ranks WHERE run_id = ?1;

-- name: delete_run_mate_keys
DELETE FROM run_mate_keys WHERE run_id = ?1;

-- name: insert_removed_mesh
INSERT OR REPLACE INTO removed_meshes (mesh_id, content_hash) SELECT id, content_hash FROM meshes WHERE id = ?1;

-- name: removed_meshes
SELECT mesh_id, content_hash FROM removed_meshes ORDER BY mesh_id;

-- A mesh's descriptors, every parameter set and scale, kept as it is removed (after its
-- removed_meshes row, before its regions go).
-- name: keep_removed_descriptors
INSERT OR REPLACE INTO removed_descriptors (mesh_id, parameter_set_id, scale_index, point_index, value)
SELECT r.mesh_id, r.parameter_set_id, d.scale_index, r.point_index, d.value
FROM regions r JOIN descriptors d ON d.region_id = r.id WHERE r.mesh_id = ?1;

-- name: removed_descriptors
SELECT point_index, value FROM removed_descriptors
WHERE mesh_id = ?1 AND parameter_set_id = ?2 AND scale_index = ?3 ORDER BY point_index;

-- The pairs of the ranked meshes to a removed mesh (PRIMARY KEY lookups per mesh, as
-- delete_profiles_from_mesh).
-- name: profiles_to_mesh
SELECT mesh_id, mesh_hash, target_hash, distances FROM profiles
WHERE parameter_set_id = ?1 AND scale_index = ?2 AND mesh_id IN (SELECT id FROM meshes) AND target_id = ?3;

-- A removed mesh's pairs (those with its content; none while a mesh of that id and content is
-- stored again), then its row.
-- name: forget_removed_profiles
DELETE FROM profiles WHERE (parameter_set_id, scale_index) IN (SELECT ps.id, s.key FROM parameter_sets ps, json_each(ps.scales) s)
  AND mesh_id IN (SELECT id FROM meshes) AND target_id = ?1 AND target_hash = substr(?2, 1, 16)
  AND NOT EXISTS (SELECT 1 FROM meshes WHERE id = ?1 AND content_hash = ?2);

-- name: forget_removed_descriptors
DELETE FROM removed_descriptors WHERE mesh_id = ?1;

-- name: forget_removed_mesh
DELETE FROM removed_meshes WHERE mesh_id = ?1;
