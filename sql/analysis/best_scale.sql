-- Usage: sqlite3 -header -column DB ".param set :cla NAME" ".read sql/analysis/best_scale.sql"
-- Table II: for each mesh, the scale of its single most distinctive region (oracle), ties to the smaller scale.
WITH best AS (
  SELECT r.mesh_id, d.scale_index, d.value,
         row_number() OVER (PARTITION BY r.mesh_id ORDER BY d.value DESC, d.scale_index ASC, r.point_index ASC) AS k
  FROM distinctions d JOIN regions r ON r.id = d.region_id JOIN distinction_runs run ON run.id = d.run_id
  JOIN classifications cf ON cf.id = run.classification_id WHERE d.value IS NOT NULL AND cf.name = :cla AND run.measure = 'dcg')
SELECT scale_index, count(*) AS meshes, round(100.0 * count(*) / (SELECT count(*) FROM best WHERE k = 1), 1) AS percent
FROM best WHERE k = 1 GROUP BY scale_index ORDER BY scale_index;
