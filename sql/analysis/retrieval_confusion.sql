-- A confusion table from retrieve (the SQL functions: docs/sql-functions.md): for every
-- classified mesh, the class of the mesh it retrieves first (what `distinct query --mesh`
-- ranks first, K = 3), counted per (query class, retrieved class); the diagonal is the
-- nearest-neighbour hits.
--   distinct sql DB "$(cat sql/analysis/retrieval_confusion.sql)" --timeout 600
SELECT q.class AS query_class, r.class AS retrieved_class, count(*) AS meshes
FROM mesh_classes q, retrieve(q.mesh, 3, 1) r
GROUP BY 1, 2
ORDER BY 1, 3 DESC;
