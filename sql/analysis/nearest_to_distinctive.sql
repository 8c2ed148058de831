-- For each class, its most distinctive region at the smallest scale (of any member) and the
-- ten regions of other meshes nearest to it by descriptor distance (similar_regions, from
-- the SQL functions: docs/sql-functions.md), with their classes: a distinctive region's
-- neighbours should be its own class's.
--   distinct sql DB "$(cat sql/analysis/nearest_to_distinctive.sql)"
-- or, in the sqlite3 shell: .load libdistinct_sqlite, then the statement.
WITH best AS (
  SELECT class, region_id, mesh, distinction, scale,
         row_number() OVER (PARTITION BY class ORDER BY distinction DESC, region_id) AS n
  FROM region_distinctions
  WHERE distinction IS NOT NULL AND scale = (SELECT min(scale) FROM region_distinctions)
)
SELECT b.class, b.mesh AS query_mesh, round(b.distinction, 3) AS distinction, s.rank, s.mesh,
       mc.class AS neighbour_class, round(s.distance, 4) AS distance
FROM best b, similar_regions(b.region_id, 10, b.scale) s
LEFT JOIN mesh_classes mc ON mc.mesh = s.mesh
WHERE b.n = 1
ORDER BY b.class, s.rank;
