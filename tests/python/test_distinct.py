"""The Python module against the C++ library's own answers (through SQL and the CLI), and
its errors: every bad input the C++ tests try raises a Python exception, never a crash."""
import json
import re
import shutil
import threading
import time

import numpy as np
import pytest

import distinct
from conftest import cli


def test_meshes_and_geometry_as_read(demo):
    with distinct.open(demo["path"], read_only=True) as db:
        rows = db.meshes()
        assert sorted(r["name"] for r in rows) == sorted(demo["classes"])
        v, t, frame = db.mesh("mug_01")
        assert v.dtype == np.float64 and v.shape[1] == 3 and v.flags.c_contiguous
        assert t.dtype == np.int32 and t.shape[1] == 3
        assert len(v) == next(r["vertices"] for r in rows if r["name"] == "mug_01")
        # The stored geometry is what read_mesh gives for the file.
        fv, ft = distinct.read_mesh(str(demo["meshes"] / "mug_01.off"))
        assert np.array_equal(v, fv) and np.array_equal(t, ft)
        assert frame["radius_max"] > 0 and len(frame["centre"]) == 3


def test_descriptors_equal_describe_and_the_scale_matrix(demo):
    with distinct.open(demo["path"], read_only=True) as db:
        d = db.descriptors("cup_02")
        assert d.dtype == np.float32 and d.shape == (2, 16, 512)
        assert np.array_equal(db.descriptors("cup_02", scale=1.0)[0], d[1])
        # The pure function computes the same descriptors from the same geometry and seed.
        v, t, _ = db.mesh("cup_02")
        fresh = distinct.describe(v, t, points=16, scales=[0.5, 1.0])
        assert np.array_equal(fresh["descriptors"], d)
        assert np.allclose(fresh["centres"], db.regions("cup_02")["centres"], atol=1e-6)
        # One scale of the whole database, rows grouped by mesh id: this mesh's block is d[0].
        values, mesh_ids, region_ids = db.scale_descriptors(0.5)
        assert values.shape == (18 * 16, 512) and len(mesh_ids) == 18 and len(region_ids) == 18 * 16
        mid = next(r["id"] for r in db.meshes() if r["name"] == "cup_02")
        at = list(mesh_ids).index(mid)
        assert np.array_equal(values[at * 16:(at + 1) * 16], d[0])
        assert list(region_ids[at * 16:(at + 1) * 16]) == list(db.regions("cup_02")["region_ids"])
        # ... and what the CLI prints for the file (JSON, 7 significant digits).
        out = json.loads(cli("describe", demo["meshes"] / "cup_02.off", "-n", 16, "-s", "0.5,1", "-f", "json"))
        first = np.array(out["descriptors"][0][3], dtype=np.float64)
        assert np.allclose(first, d[0][3], rtol=1e-5, atol=1e-7)


def test_scores_equal_sql_and_the_cli(demo):
    with distinct.open(demo["path"], read_only=True) as db:
        s = db.region_scores("chair_00", scale=0.5)
        assert s.dtype == np.float64 and s.shape == (16,)
        assert np.all((s >= 0) & (s <= 1))
        sql = ("SELECT distinction FROM region_distinctions WHERE mesh = 'chair_00' AND scale = 0.5 "
               "ORDER BY point_index")
        assert [row[0] for row in db.query(sql)] == list(s)
        printed = json.loads(cli("sql", demo["path"], sql, "-f", "json"))
        assert np.allclose([row["distinction"] for row in printed], s, rtol=1e-12)
        run = db.run("chair_00", scale=0.5)
        assert run["fresh"] and run["method"] == "exact" and run["classification"] == "demo"
        vm = db.vertex_map("chair_00", scale=0.5)
        v, _, _ = db.mesh("chair_00")
        assert vm.dtype == np.float32 and vm.shape == (len(v),)
        assert np.nanmin(vm) >= 0 and np.nanmax(vm) <= 1
        # The pictures' shared colour range: quantiles (nearest rank) of every score at the scale.
        every = sorted(row[0] for row in db.query(
            "SELECT distinction FROM region_distinctions WHERE scale = 0.5 AND distinction IS NOT NULL"))
        lo, hi = db.score_range(scale=0.5)
        nearest = lambda q: every[int(q * (len(every) - 1) + 0.5)]  # nearest rank, halves up (as the C++)
        assert lo == nearest(0.05) and hi == nearest(0.95)
        assert db.score_range(scale=0.5, lower=0, upper=1) == (every[0], every[-1])
        with pytest.raises(ValueError):
            db.score_range(scale=0.5, lower=0.9, upper=0.1)
        # The SQL functions are there too (docs/sql-functions.md): nearest regions, retrieval.
        rid = db.query("SELECT id FROM regions ORDER BY id LIMIT 1")[0][0]
        near = db.query(f"SELECT rank, mesh, method FROM similar_regions({rid}, 3)")
        assert [r[0] for r in near] == [1, 2, 3] and all(r[2] == "exact" for r in near)
        assert [r[0] for r in db.query("SELECT mesh FROM retrieve('chair_00', 3, 3)")] == \
            [mesh for mesh, _, _ in db.retrieve("chair_00", k=3, top=3)]
        # Blobs come back as bytes.
        blob = db.query("SELECT value FROM descriptors LIMIT 1")[0][0]
        assert isinstance(blob, bytes) and len(blob) == 512 * 4


def test_retrieval_equals_the_cli(demo):
    with distinct.open(demo["path"], read_only=True) as db:
        got = db.retrieve("mug_01", k=3, top=5)
        want = json.loads(cli("query", demo["path"], "--mesh", "mug_01", "--k", 3, "--top", 5, "--json"))["results"]
        assert [g[0] for g in got] == [w["mesh"] for w in want]
        assert [g[1] for g in got] == [w["class"] for w in want]
        assert np.allclose([g[2] for g in got], [w["cost"] for w in want], rtol=1e-5)
        # A mesh given as arrays is a query from outside the database.
        v, t = distinct.read_mesh(str(demo["meshes"] / "mug_01.off"))
        outside = db.retrieve((v, t), k=3, top=5)
        assert len(outside) == 5 and all(a[2] <= b[2] for a, b in zip(outside, outside[1:]))
        # plain=True is the paper's matching, as `distinct query --plain` and SQL retrieve's plain column.
        plain = db.retrieve("mug_01", k=3, top=5, plain=True)
        want = json.loads(cli("query", demo["path"], "--mesh", "mug_01", "--top", 5, "--plain", "--json"))["results"]
        assert [g[0] for g in plain] == [w["mesh"] for w in want]
        assert np.allclose([g[2] for g in plain], [w["cost"] for w in want], rtol=1e-5)
        assert [g[2] for g in plain] != [g[2] for g in got]
        sql = db.query("SELECT mesh, cost FROM retrieve WHERE query = 'mug_01' AND top = 5 AND plain = 1")
        assert [r[0] for r in sql] == [g[0] for g in plain]
        with pytest.raises(ValueError, match="plain must be 0 or 1"):
            db.query("SELECT * FROM retrieve('mug_01', 3, 5, NULL, NULL, 0, 2)")


def test_evaluate_equals_eval_json(demo, tmp_path):
    path = str(tmp_path / "eval.db")
    shutil.copy(demo["path"], path)  # eval keeps its selections: a copy of its own
    with distinct.open(path) as db:
        got = db.evaluate(methods=["distinction", "random", "oracle"], k=[1, 3], protocol="both")
    want = json.loads(cli("eval", path, "--methods", "distinction,random,oracle", "--k", "1,3", "--json"))
    assert [(g["method"], g["K"], g["protocol"]) for g in got] == [(w["method"], w["K"], w["protocol"]) for w in want]
    for g, w in zip(got, want):
        for stat in ("NN", "FT", "ST", "E", "DCG"):
            assert abs(g[stat] - w[stat]) <= 0.05 + 1e-9, (g, w)  # the CLI prints one decimal
        assert g["unmatched"] == w["unmatched"] and g["seeds"] == w["seeds"]
    with pytest.raises(ValueError):
        distinct.open(path).evaluate(methods=["best"])


def test_evaluation_comparisons_are_eval_paired_table(demo, tmp_path):
    # The paired statistics live in the engine's EvaluationReport: the module and the CLI print
    # the same comparisons, in the same order.
    path = str(tmp_path / "paired.db")
    shutil.copy(demo["path"], path)
    with distinct.open(path) as db:
        got = db.evaluation(methods=["distinction", "random"], k=[1], protocol="strict", against_plain=True)
    assert [r["method"] for r in got["plain_rows"]] == ["distinction"]
    text = cli("eval", path, "--methods", "distinction,random", "--k", "1", "--protocol", "strict", "--against-plain")
    table = text.split("resamplings]\n", 1)[1].splitlines()[1:]  # past the header
    rows = [line for line in table if line.startswith("distinction - ")]
    assert [c["comparison"] for c in got["comparisons"]] == [re.split(r"\s{2,}", r)[0] for r in rows]
    assert len(rows) == 2
    for c, line in zip(got["comparisons"], rows):
        dcg = float(re.split(r"\s{2,}", line.strip())[-1].split(" ")[0])
        assert abs(c["DCG"]["mean"] - dcg) <= 0.05 + 1e-9, (c, line)
        assert c["DCG"]["low"] <= c["DCG"]["mean"] <= c["DCG"]["high"]


def test_write_side_relabel_stale_and_remove(demo, tmp_path):
    path = str(tmp_path / "copy.db")
    shutil.copy(demo["path"], path)
    with distinct.open(path) as db:
        db.relabel("demo", "mug_00", "cup")
        with pytest.raises(distinct.StaleError) as e:
            db.region_scores("mug_00", scale=0.5)
        assert e.value.code == "stale"
        stale = db.region_scores("mug_00", scale=0.5, allow_stale=True)
        assert stale.shape == (16,)
        with pytest.raises(distinct.StaleError):
            db.retrieve("chair_00", k=3, top=3)
        assert len(db.retrieve("chair_00", k=3, top=3, allow_stale=True)) == 3
        assert db.recompute()["scores_written"] > 0
        assert db.run("mug_00", scale=0.5)["fresh"]
        assert db.remove(["mug_00"]) == 1
        assert len(db.meshes()) == 17
        exact = db.recompute()  # the others re-scored from their stored class-mate ranks
        assert exact["rows_ranked"] == 0 and exact["rows_rescored"] == 17 * 16 * 2
        assert db.vertex_map("cup_00", scale=0.5).shape == (len(db.mesh("cup_00")[0]),)
        approx = db.recompute(approx=True, neighbors=32, checks=64)
        assert approx["ann_lists_searched"] == 17 * 16 * 2
        assert db.run("cup_00", scale=1.0, method="approx")["method"].startswith("approx")
        # faiss's index: built and stored beside the runs; another name is a clear error.
        ivf = db.recompute(approx=True, neighbors=32, checks=4, index="ivfpq")
        assert ivf["ann_built"] == 2 and ivf["ann_lists_searched"] == 17 * 16 * 2
        with pytest.raises(ValueError, match="index must be kmeans or ivfpq"):
            db.recompute(approx=True, index="hnsw")


def test_learn_a_projection_and_describe_another_database_with_it(demo, tmp_path):
    proj = str(tmp_path / "demo.proj")
    with distinct.open(demo["path"], read_only=True) as db:
        learned = db.learn_projection(proj, samples=200)
        assert learned["input"] == 512 and 1 <= learned["output"] <= 512 and learned["pairs"] > 0
        assert learned["trained_on"] == 18
        assert db.projection_use()["id"] is None
        plain = db.descriptors("mug_01", scale=1.0)
        hashes = sorted(row[0] for row in db.query("SELECT content_hash FROM meshes"))
    # The same file the CLI writes: its header, the training meshes' content hashes, then the matrix.
    with open(proj, "rb") as f:
        assert f.readline() == b"distinct-projection 2 512 %d 18\n" % learned["output"]
        assert [f.readline().decode().strip() for _ in hashes] == hashes
        offset = f.tell()
    with distinct.open(str(tmp_path / "mapped.db"), create=True) as db:
        assert db.ingest([str(demo["meshes"])], points=16, scales=[0.5, 1.0], projection=proj)["added"] == 18
        assert db.query("SELECT dimension FROM parameter_sets")[0][0] == learned["output"]
        assert db.query("SELECT id FROM projections")[0][0] == learned["id"]
        db.classify("demo", demo["classes"])
        assert db.projection_use() == {"id": learned["id"], "provenance": True, "trained_meshes": 18, "members": 18,
                                       "members_trained": 18}
        mapped = db.descriptors("mug_01", scale=1.0)
    matrix = np.fromfile(proj, dtype="<f4", offset=offset).reshape(512, -1)
    np.testing.assert_allclose(mapped, plain @ matrix, rtol=1e-4, atol=1e-5)
    with pytest.raises(distinct.NotFoundError):
        distinct.open(str(tmp_path / "mapped.db")).ingest([str(demo["meshes"])], projection=str(tmp_path / "none.proj"))


def test_errors_are_exceptions(demo, tmp_path):
    with pytest.raises(distinct.NotFoundError) as e:
        distinct.open(str(tmp_path / "none.db"))
    assert isinstance(e.value, FileNotFoundError) and e.value.code == "not_found"
    (tmp_path / "text.db").write_text("this is not a database, just text that is long enough to matter....\n" * 4)
    with pytest.raises(distinct.CorruptionError):
        distinct.open(str(tmp_path / "text.db"))
    with pytest.raises(distinct.ParseError):
        (tmp_path / "bad.off").write_text("OFF\n3 1 0\n0 0 0\n1 0 0\n")
        distinct.read_mesh(str(tmp_path / "bad.off"))
    db = distinct.open(demo["path"], read_only=True)
    with pytest.raises(ValueError):
        db.region_scores("mug_01", measure="best")
    with pytest.raises(distinct.NotFoundError):
        db.mesh("no such mesh")
    with pytest.raises(distinct.InvalidArgumentError):
        db.descriptors("mug_01", scale=3.0)
    with pytest.raises(distinct.Error):
        db.query("DELETE FROM meshes")
    with pytest.raises(ValueError):
        db.retrieve(42)
    with pytest.raises(ValueError):
        db.classify("x", {"mug_01": 3})
    db.close()
    assert db.closed
    with pytest.raises(ValueError, match="closed"):
        db.meshes()


TRI = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=np.float64)
FACES = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], dtype=np.int32)


@pytest.mark.parametrize("vertices, triangles, why", [
    (np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int32), "empty mesh"),
    (TRI, np.array([[0, 1, 7]], dtype=np.int32), "index out of range"),
    (TRI, np.array([[0, 1, -1]], dtype=np.int32), "negative index"),
    (np.where(np.arange(12).reshape(4, 3) == 4, np.nan, TRI), FACES, "NaN vertex"),
    (TRI[:, :2], FACES, "vertices of shape (n, 2)"),
    (TRI, FACES[:, :2], "triangles of shape (t, 2)"),
    (TRI, FACES.astype(np.float64) + 0.5, "float triangles"),
    (np.array([["a", "b", "c"]]), FACES, "string vertices"),
    (TRI.astype(np.complex128), FACES, "complex vertices"),
    (TRI.astype(bool), FACES, "bool vertices"),
    (TRI.astype(str), FACES, "string array vertices"),
    (TRI.tolist(), [[0.0, 2.0, 1.0], [0.0, 1.0, 3.0], [0.0, 3.0, 2.0], [1.0, 2.0, 3.5]], "float list triangles"),
    (TRI, FACES.astype(bool), "bool triangles"),
    (TRI, np.array([[0, 0, 0]], dtype=np.int32), "zero area"),
])
def test_bad_meshes_are_value_errors(vertices, triangles, why):
    with pytest.raises(ValueError):
        distinct.describe(vertices, triangles, points=4)


def test_lists_of_numbers_are_meshes_too():
    a = distinct.describe(TRI.tolist(), FACES.tolist(), points=4, scales=[1.0])
    b = distinct.describe(TRI, FACES, points=4, scales=[1.0])
    assert np.array_equal(a["descriptors"], b["descriptors"])


def test_conflicting_open_and_empty_classification(demo, tmp_path):
    with pytest.raises(distinct.InvalidArgumentError, match="create and read_only"):
        distinct.open(str(tmp_path / "new.db"), create=True, read_only=True)
    assert not (tmp_path / "new.db").exists()
    copy = tmp_path / "copy.db"
    shutil.copy(demo["path"], copy)
    with distinct.open(str(copy)) as db:
        with pytest.raises(distinct.InvalidArgumentError, match="no classes"):
            db.classify("empty", {})
        assert not db.query("SELECT 1 FROM classifications WHERE name = 'empty'")


def test_describe_a_good_mesh_and_bad_options():
    out = distinct.describe(TRI, FACES, points=8, scales=[0.5])
    assert out["descriptors"].shape == (1, 8, 512)
    assert np.all(np.isfinite(out["descriptors"]))
    with pytest.raises(ValueError):
        distinct.describe(TRI, FACES, points=0)
    with pytest.raises(ValueError):
        distinct.describe(TRI, FACES, points=8, scales=[-1.0])


def test_the_gil_is_released_while_describing():
    done = threading.Event()
    result = {}

    def work():
        result["d"] = distinct.describe(TRI, FACES, points=384)
        done.set()

    worker = threading.Thread(target=work)
    start = time.monotonic()
    worker.start()
    ticks = 0
    while not done.is_set():
        ticks += 1  # runs only while the worker does not hold the GIL
        time.sleep(0.001)
    worker.join()
    took = time.monotonic() - start
    assert result["d"]["descriptors"].shape == (4, 384, 512)
    # Held for the whole call, the main thread would have ticked about once.
    assert took < 0.05 or ticks >= 10, (took, ticks)
