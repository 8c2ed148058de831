-- Usage: sqlite3 -header -column DB ".param set :cla NAME" [".param set :method approx..."] ".read sql/analysis/where_distinctive.sql"
-- Per class: how far from the centre (in radius_max) each mesh's 5 most distinctive region
-- centres lie (mean over the 4 scales of a centre's distinction), against all its centres.
-- Fresh DCG runs only; :method defaults to 'exact'.
WITH s AS (SELECT mesh_id, region_id AS rid, class, avg(distinction) AS v, x, y, z
           FROM region_distinctions
           WHERE classification = :cla AND measure = 'dcg' AND method = coalesce(:method, 'exact')
           GROUP BY region_id),
ranked AS (SELECT s.*, row_number() OVER (PARTITION BY mesh_id ORDER BY v DESC, rid) AS k FROM s),
geo AS (SELECT ranked.*, sqrt((x - m.centre_x) * (x - m.centre_x) + (y - m.centre_y) * (y - m.centre_y) +
                              (z - m.centre_z) * (z - m.centre_z)) / m.radius_max AS rad
        FROM ranked JOIN meshes m ON m.id = ranked.mesh_id)
SELECT class, count(DISTINCT mesh_id) AS meshes,
       round(avg(CASE WHEN k <= 5 THEN rad END), 2) AS top5_radius, round(avg(rad), 2) AS all_radius,
       round(avg(CASE WHEN k <= 5 THEN v END), 3) AS top5_dcg, round(avg(v), 3) AS mean_dcg
FROM geo WHERE class IS NOT NULL
GROUP BY class ORDER BY class;
