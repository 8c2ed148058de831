-- How far one database's distinction run is from another's (e.g. --approx against exact):
-- per scale, the mean absolute difference of region scores and Spearman's rank correlation
-- (Pearson correlation of the scores' ranks; ties get their mean rank). Regions are matched
-- by mesh name and point index, so the two databases may be separate ingests.
--   sqlite3 approx.db "ATTACH 'exact.db' AS other" ".param set :cla shrec07" ".read sql/analysis/compare_runs.sql"
WITH
a AS (SELECT m.name AS mesh, r.point_index, d.scale_index, d.value
      FROM distinctions d JOIN distinction_runs run ON run.id = d.run_id
      JOIN classifications c ON c.id = run.classification_id AND c.name = :cla
      JOIN regions r ON r.id = d.region_id JOIN meshes m ON m.id = r.mesh_id WHERE d.value IS NOT NULL),
b AS (SELECT m.name AS mesh, r.point_index, d.scale_index, d.value
      FROM other.distinctions d JOIN other.distinction_runs run ON run.id = d.run_id
      JOIN other.classifications c ON c.id = run.classification_id AND c.name = :cla
      JOIN other.regions r ON r.id = d.region_id JOIN other.meshes m ON m.id = r.mesh_id WHERE d.value IS NOT NULL),
pairs AS (SELECT a.scale_index, a.value AS x, b.value AS y FROM a JOIN b USING (mesh, point_index, scale_index)),
ranked AS (SELECT scale_index, x, y,
                  rank() OVER (PARTITION BY scale_index ORDER BY x) + (count(*) OVER (PARTITION BY scale_index, x) - 1) / 2.0 AS rx,
                  rank() OVER (PARTITION BY scale_index ORDER BY y) + (count(*) OVER (PARTITION BY scale_index, y) - 1) / 2.0 AS ry
           FROM pairs),
stats AS (SELECT scale_index, count(*) AS n, avg(abs(x - y)) AS mad, avg(x) AS mx, avg(y) AS my,
                 avg(rx) AS mrx, avg(ry) AS mry FROM ranked GROUP BY scale_index)
SELECT s.scale_index, json_extract(ps.scales, '$[' || s.scale_index || ']') AS scale, s.n AS regions,
       printf('%.4f', s.mad) AS mean_abs_diff, printf('%.4f', s.mx) AS mean_this, printf('%.4f', s.my) AS mean_other,
       printf('%.4f', (SELECT sum((r.rx - s.mrx) * (r.ry - s.mry)) /
                              sqrt(sum((r.rx - s.mrx) * (r.rx - s.mrx)) * sum((r.ry - s.mry) * (r.ry - s.mry)))
                       FROM ranked r WHERE r.scale_index = s.scale_index)) AS spearman
FROM stats s, (SELECT scales FROM parameter_sets ORDER BY id LIMIT 1) ps
ORDER BY s.scale_index;
