-- Usage: sqlite3 -header -column DB ".param set :cla NAME" ".read sql/analysis/where_distinctive.sql"
-- Per class: how far from the centre (in radius_max) each mesh's 5 most distinctive region
-- centres lie (mean over the 4 scales of a centre's distinction), against all its centres.
WITH s AS (SELECT r.mesh_id, r.id AS rid, avg(d.value) AS v, r.x, r.y, r.z
           FROM distinctions d JOIN regions r ON r.id = d.region_id JOIN distinction_runs run ON run.id = d.run_id
           JOIN classifications cf ON cf.id = run.classification_id WHERE cf.name = :cla AND run.measure = 'dcg'
           GROUP BY r.id),
ranked AS (SELECT s.*, row_number() OVER (PARTITION BY mesh_id ORDER BY v DESC, rid) AS k FROM s),
geo AS (SELECT ranked.*, sqrt((x - m.centre_x) * (x - m.centre_x) + (y - m.centre_y) * (y - m.centre_y) +
                              (z - m.centre_z) * (z - m.centre_z)) / m.radius_max AS rad
        FROM ranked JOIN meshes m ON m.id = ranked.mesh_id)
SELECT c.class, count(DISTINCT geo.mesh_id) AS meshes,
       round(avg(CASE WHEN k <= 5 THEN rad END), 2) AS top5_radius, round(avg(rad), 2) AS all_radius,
       round(avg(CASE WHEN k <= 5 THEN v END), 3) AS top5_dcg, round(avg(v), 3) AS mean_dcg
FROM geo JOIN mesh_classes c ON c.mesh_id = geo.mesh_id AND c.classification = :cla
GROUP BY c.class ORDER BY c.class;
