-- Usage: sqlite3 -header -column DB ".param set :cla NAME" [".param set :method approx..."] ".read sql/analysis/best_scale.sql"
-- Table II: for each mesh, the scale of its single most distinctive region (oracle), ties to
-- the smaller scale. Fresh DCG runs only (region_distinctions); :method defaults to 'exact'.
WITH best AS (
  SELECT mesh_id, scale_index,
         row_number() OVER (PARTITION BY mesh_id ORDER BY distinction DESC, scale_index ASC, point_index ASC) AS k
  FROM region_distinctions
  WHERE distinction IS NOT NULL AND classification = :cla AND measure = 'dcg' AND method = coalesce(:method, 'exact'))
SELECT scale_index, count(*) AS meshes, round(100.0 * count(*) / (SELECT count(*) FROM best WHERE k = 1), 1) AS percent
FROM best WHERE k = 1 GROUP BY scale_index ORDER BY scale_index;
