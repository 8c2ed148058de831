-- How far one distinction run is from another in the same database (e.g. --approx against
-- exact, side by side): per scale, the mean absolute difference of region scores and
-- Spearman's rank correlation (Pearson correlation of the scores' ranks; ties get their mean
-- rank). Fresh runs of classification :cla and measure :measure (default dcg); run a is
-- method :a (default 'exact'), run b method :b (default: the newest other fresh run).
--   sqlite3 -header -column DB ".param set :cla shrec07" ".read sql/analysis/compare_runs.sql"
WITH
runs AS MATERIALIZED (SELECT run_id, method, computed_at FROM distinction_status
                      WHERE classification = :cla AND measure = coalesce(:measure, 'dcg') AND state = 'fresh'),
ra AS (SELECT run_id, method FROM runs WHERE method = coalesce(:a, 'exact')),
rb AS (SELECT run_id, method FROM runs WHERE (:b IS NULL AND method <> coalesce(:a, 'exact')) OR method = :b
       ORDER BY computed_at DESC LIMIT 1),
-- Matched through the distinctions primary key (run, region, scale): one lookup per score.
pairs AS MATERIALIZED (
  SELECT da.scale_index, da.value AS x, db.value AS y
  FROM distinctions da
  JOIN distinctions db ON db.run_id = (SELECT run_id FROM rb) AND db.region_id = da.region_id AND db.scale_index = da.scale_index
  WHERE da.run_id = (SELECT run_id FROM ra) AND da.value IS NOT NULL AND db.value IS NOT NULL),
-- Ranks with ties at their mean rank: (first + last rank of the tied group) / 2, where rank()
-- is the first and count(*) over the same window (default frame: every row up to the
-- current one's last peer) is the last, so each variable is sorted once; the correlation
-- then takes one pass of sums. (The two windows are most of the time: about 0.3 s each over
-- SHREC07's 203,776 pairs.)
ranked AS (
  SELECT scale_index, (rank() OVER wx + count(*) OVER wx) / 2.0 AS rx, (rank() OVER wy + count(*) OVER wy) / 2.0 AS ry
  FROM pairs
  WINDOW wx AS (PARTITION BY scale_index ORDER BY x), wy AS (PARTITION BY scale_index ORDER BY y)),
stats AS (SELECT scale_index, count(*) AS n, avg(abs(x - y)) AS mad, avg(x) AS mx, avg(y) AS my FROM pairs GROUP BY scale_index),
corr AS (
  SELECT scale_index, (sxy - sx * sy / n) / sqrt((sxx - sx * sx / n) * (syy - sy * sy / n)) AS rho
  FROM (SELECT scale_index, count(*) AS n, sum(rx) AS sx, sum(ry) AS sy, sum(rx * rx) AS sxx, sum(ry * ry) AS syy,
               sum(rx * ry) AS sxy
        FROM ranked GROUP BY scale_index))
SELECT (SELECT method FROM ra) AS run_a, (SELECT method FROM rb) AS run_b, s.scale_index,
       json_extract(ps.scales, '$[' || s.scale_index || ']') AS scale, s.n AS regions,
       printf('%.4f', s.mad) AS mean_abs_diff, printf('%.4f', s.mx) AS mean_a, printf('%.4f', s.my) AS mean_b,
       printf('%.4f', c.rho) AS spearman
FROM stats s JOIN corr c USING (scale_index), (SELECT scales FROM parameter_sets ORDER BY id LIMIT 1) ps
ORDER BY s.scale_index;
