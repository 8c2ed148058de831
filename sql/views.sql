-- Views for reading the store from SQL (`distinct sql` or the stock sqlite3 shell).
-- Recreated whenever this file changes (its hash is kept in the `meta` table).

-- Each mesh with its class in every classification.
CREATE VIEW mesh_classes AS
SELECT m.id AS mesh_id, m.name AS mesh, cf.name AS classification, c.name AS class,
       p.name AS parent_class
FROM memberships ms
JOIN meshes m ON m.id = ms.mesh_id
JOIN classifications cf ON cf.id = ms.classification_id
JOIN classes c ON c.id = ms.class_id
LEFT JOIN classes p ON p.id = c.parent_id;

-- Every stored region with its mesh name, centre, normal and descriptor per scale.
CREATE VIEW region_descriptors AS
SELECT r.id AS region_id, m.name AS mesh, r.parameter_set_id, r.point_index,
       r.x, r.y, r.z, r.nx, r.ny, r.nz, d.scale_index,
       json_extract(ps.scales, '$[' || d.scale_index || ']') AS scale, d.value AS descriptor
FROM regions r
JOIN meshes m ON m.id = r.mesh_id
JOIN parameter_sets ps ON ps.id = r.parameter_set_id
JOIN descriptors d ON d.region_id = r.id;

-- Regions with their mesh's class in each classification (for per-class queries).
CREATE VIEW region_classes AS
SELECT r.id AS region_id, m.name AS mesh, r.parameter_set_id, r.point_index, r.x, r.y, r.z,
       cf.name AS classification, c.name AS class
FROM regions r
JOIN meshes m ON m.id = r.mesh_id
JOIN memberships ms ON ms.mesh_id = m.id
JOIN classifications cf ON cf.id = ms.classification_id
JOIN classes c ON c.id = ms.class_id;

-- (mesh, parameter set) pairs whose descriptors are missing or were computed from other
-- content: what a recompute has to do. Stale is a query, never a flag.
CREATE VIEW stale_descriptors AS
SELECT m.id AS mesh_id, m.name AS mesh, ps.id AS parameter_set_id,
       CASE WHEN dr.mesh_id IS NULL THEN 'missing' ELSE 'mesh changed' END AS reason
FROM meshes m
CROSS JOIN parameter_sets ps
LEFT JOIN descriptor_runs dr ON dr.mesh_id = m.id AND dr.parameter_set_id = ps.id
WHERE dr.mesh_id IS NULL OR dr.mesh_hash <> m.content_hash;

-- Per classification: its version, classes, members and pending (absent) models.
CREATE VIEW classification_summary AS
SELECT cf.id AS classification_id, cf.name AS classification, cf.version, cf.source,
       (SELECT count(*) FROM classes c WHERE c.classification_id = cf.id) AS classes,
       (SELECT count(*) FROM memberships ms WHERE ms.classification_id = cf.id) AS members,
       (SELECT count(*) FROM pending_memberships pm WHERE pm.classification_id = cf.id) AS pending
FROM classifications cf;

-- Each distinction run and whether it is still fresh: its classification unchanged and the
-- ranked meshes (those with fresh descriptors for its parameter set) the same.
CREATE VIEW distinction_status AS
SELECT run.id AS run_id, cf.name AS classification, run.parameter_set_id, run.measure, run.method, run.neighbors,
       run.computed_at,
       CASE
         WHEN run.classification_version <> cf.version THEN 'stale: classification changed'
         WHEN run.meshes_fingerprint <> coalesce((
           SELECT group_concat(id || ':' || content_hash, ',') FROM (
             SELECT m.id, m.content_hash FROM descriptor_runs dr JOIN meshes m ON m.id = dr.mesh_id
             WHERE dr.parameter_set_id = run.parameter_set_id AND dr.mesh_hash = m.content_hash ORDER BY m.id)), '')
           THEN 'stale: meshes changed'
         ELSE 'fresh'
       END AS state
FROM distinction_runs run JOIN classifications cf ON cf.id = run.classification_id;

-- Distinction of every region at every scale, from fresh runs only: a stale score is never
-- served here (read distinctions directly to see old ones). Runs of different methods (exact,
-- approx ...) of one classification and measure stand side by side: pick one with
-- `WHERE method = 'exact'` (or `method LIKE 'approx%'`). The fresh runs and the scales are
-- computed once per query (materialized), not per row.
CREATE VIEW region_distinctions AS
WITH fresh AS MATERIALIZED (
  SELECT st.run_id, st.classification, run.classification_id, st.measure, st.method, st.neighbors
  FROM distinction_status st JOIN distinction_runs run ON run.id = st.run_id WHERE st.state = 'fresh'),
scales AS MATERIALIZED (
  SELECT p.id AS parameter_set_id, j.key AS scale_index, j.value AS scale FROM parameter_sets p, json_each(p.scales) j)
SELECT d.region_id, r.mesh_id, m.name AS mesh, f.classification, c.name AS class, f.measure, f.method, f.neighbors,
       d.run_id, r.parameter_set_id, r.point_index, r.x, r.y, r.z, d.scale_index, sc.scale, d.value AS distinction
FROM fresh f
JOIN distinctions d ON d.run_id = f.run_id
JOIN regions r ON r.id = d.region_id
JOIN meshes m ON m.id = r.mesh_id
JOIN scales sc ON sc.parameter_set_id = r.parameter_set_id AND sc.scale_index = d.scale_index
LEFT JOIN memberships ms ON ms.classification_id = f.classification_id AND ms.mesh_id = r.mesh_id
LEFT JOIN classes c ON c.id = ms.class_id;

-- Stored region selections for retrieval (`distinct eval`, docs/retrieval.md "Retrieval"), one row per
-- set, with its state: stale when its run is, when the run was recomputed after the
-- selection, or when a selected mesh changed.
CREATE VIEW selection_status AS
WITH st AS MATERIALIZED (SELECT run_id, classification, computed_at, state FROM distinction_status),
agg AS MATERIALIZED (
  SELECT s.run_id, s.method, s.scope, s.settings, count(DISTINCT s.mesh_id) AS meshes, count(*) AS regions,
         min(s.run_computed_at) AS first_at, max(s.run_computed_at) AS last_at,
         sum(s.mesh_hash <> m.content_hash) AS changed
  FROM selections s JOIN meshes m ON m.id = s.mesh_id
  GROUP BY s.run_id, s.method, s.scope, s.settings)
SELECT agg.run_id, st.classification, agg.method, agg.scope, agg.settings, agg.meshes, agg.regions,
       CASE
         WHEN st.state <> 'fresh' THEN st.state
         WHEN agg.first_at <> st.computed_at OR agg.last_at <> st.computed_at THEN 'stale: distinction recomputed'
         WHEN agg.changed > 0 THEN 'stale: meshes changed'
         ELSE 'fresh'
       END AS state
FROM agg JOIN st ON st.run_id = agg.run_id;

-- The selected regions of fresh selection sets only, in the order taken.
CREATE VIEW selected_regions AS
WITH fresh AS MATERIALIZED (SELECT run_id, classification, method, scope, settings FROM selection_status WHERE state = 'fresh')
SELECT f.classification, s.method, s.scope, s.settings, m.name AS mesh, s.rank, s.region_id, r.point_index, r.x, r.y, r.z
FROM selections s
JOIN fresh f ON f.run_id = s.run_id AND f.method = s.method AND f.scope = s.scope AND f.settings = s.settings
JOIN meshes m ON m.id = s.mesh_id JOIN regions r ON r.id = s.region_id;
