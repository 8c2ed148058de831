-- Usage: sqlite3 -header -column DB ".param set :cla NAME" ".read sql/analysis/scales_by_class.sql"
-- Per class: mean distinction at each scale.
SELECT c.class,
  round(avg(CASE WHEN d.scale_index = 0 THEN d.value END), 3) AS s025,
  round(avg(CASE WHEN d.scale_index = 1 THEN d.value END), 3) AS s05,
  round(avg(CASE WHEN d.scale_index = 2 THEN d.value END), 3) AS s1,
  round(avg(CASE WHEN d.scale_index = 3 THEN d.value END), 3) AS s2
FROM distinctions d JOIN regions r ON r.id = d.region_id JOIN distinction_runs run ON run.id = d.run_id
JOIN classifications cf ON cf.id = run.classification_id AND cf.name = :cla AND run.measure = 'dcg'
JOIN mesh_classes c ON c.mesh_id = r.mesh_id AND c.classification = :cla
GROUP BY c.class ORDER BY c.class;
