-- Usage: sqlite3 -header -column DB ".param set :cla NAME" [".param set :method approx..."] ".read sql/analysis/scales_by_class.sql"
-- Per class: mean distinction at each scale. Fresh DCG runs only; :method defaults to 'exact'.
SELECT class,
  round(avg(CASE WHEN scale_index = 0 THEN distinction END), 3) AS s025,
  round(avg(CASE WHEN scale_index = 1 THEN distinction END), 3) AS s05,
  round(avg(CASE WHEN scale_index = 2 THEN distinction END), 3) AS s1,
  round(avg(CASE WHEN scale_index = 3 THEN distinction END), 3) AS s2
FROM region_distinctions
WHERE classification = :cla AND measure = 'dcg' AND method = coalesce(:method, 'exact')
GROUP BY class ORDER BY class;
