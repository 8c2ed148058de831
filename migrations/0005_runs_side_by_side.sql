-- Schema version 5: runs of different methods side by side. A distinction run was keyed by
-- (parameter set, classification, measure), so an `--approx` recompute overwrote the exact
-- run in place; the key now includes the method and its neighbour count, so one database can
-- hold an exact and approximate runs of the same classification and measure (views serve
-- every fresh run with its method; users pick one). SQLite cannot drop a UNIQUE constraint,
-- so the table is rebuilt (foreign keys are off while migrations run; distinctions and
-- vertex_maps keep their run ids). The views that read the table are dropped first and
-- recreated from sql/views.sql after the migrations.
DROP VIEW IF EXISTS region_distinctions;
DROP VIEW IF EXISTS distinction_status;

CREATE TABLE distinction_runs_v5 (
  id                      INTEGER PRIMARY KEY,
  parameter_set_id        INTEGER NOT NULL REFERENCES parameter_sets(id) ON DELETE CASCADE,
  classification_id       INTEGER NOT NULL REFERENCES classifications(id) ON DELETE CASCADE,
  measure                 TEXT NOT NULL,          -- dcg | nn | ft | e
  classification_version  INTEGER NOT NULL,       -- classifications.version when computed
  meshes_fingerprint      TEXT NOT NULL,          -- 'id:content_hash,...' of the ranked meshes, by id
  sigma                   REAL NOT NULL,          -- vertex-map Gaussian width / radius_max
  computed_at             TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')),
  method                  TEXT NOT NULL DEFAULT 'exact',  -- 'exact' or 'approx checks=... <index>'
  neighbors               INTEGER NOT NULL DEFAULT 0,     -- approx: nearest descriptors per query; 0 for exact
  UNIQUE (parameter_set_id, classification_id, measure, method, neighbors)
);
INSERT INTO distinction_runs_v5 (id, parameter_set_id, classification_id, measure, classification_version,
                                 meshes_fingerprint, sigma, computed_at, method, neighbors)
SELECT id, parameter_set_id, classification_id, measure, classification_version, meshes_fingerprint, sigma,
       computed_at, method, coalesce(neighbors, 0)
FROM distinction_runs;
DROP TABLE distinction_runs;
ALTER TABLE distinction_runs_v5 RENAME TO distinction_runs;
