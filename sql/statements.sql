-- Named statements used by the engine (engine/store/). Each starts at a "-- name: NAME" line.

-- name: mesh_by_name
SELECT id, content_hash FROM meshes WHERE name = ?1;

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
