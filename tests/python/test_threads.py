"""One Database object shared by threads (issue 38 items 1 and 2): calls on one object run one
at a time, close() waits for a running call, and a call on a closed database raises
InvalidArgumentError instead of crashing the interpreter, for the calls that release the GIL
as for the others. The stress test runs DISTINCT_STRESS_SECONDS (default 15) per thread
count, two and four threads: a writer that relabels and recomputes, readers that query,
retrieve, read scores and meshes; the only exception a reader may see is StaleError (it read
between a relabel and its recompute)."""
import os
import shutil
import threading
import time

import numpy as np
import pytest

import distinct

STRESS_SECONDS = float(os.environ.get("DISTINCT_STRESS_SECONDS", "15"))


@pytest.fixture
def own_db(demo, tmp_path):
    """A private copy of the demo database: these tests write to it."""
    path = tmp_path / "threads.db"
    shutil.copy(demo["path"], path)
    return str(path)


def test_calls_on_a_closed_database_raise(demo, tmp_path):
    db = distinct.open(demo["path"], read_only=True)
    db.close()
    db.close()  # twice is harmless
    assert db.closed
    tri = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=np.float64)
    faces = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], dtype=np.int32)
    calls = {
        "recompute": lambda: db.recompute(),
        "ingest": lambda: db.ingest([str(demo["meshes"])]),
        "retrieve by name": lambda: db.retrieve("mug_01"),
        "retrieve a mesh": lambda: db.retrieve((tri, faces)),
        "evaluate": lambda: db.evaluate(methods=["distinction"], k=[1]),
        "learn_projection": lambda: db.learn_projection(str(tmp_path / "x.proj")),
        "meshes": lambda: db.meshes(),
        "region_scores": lambda: db.region_scores("mug_01"),
        "classify": lambda: db.classify("x", {"mug_01": "mug"}),
        "relabel": lambda: db.relabel("demo", "mug_01", "cup"),
        "remove": lambda: db.remove(["mug_01"]),
        "path": lambda: db.path,
    }
    for name, call in calls.items():
        with pytest.raises(distinct.InvalidArgumentError, match="closed"):
            call()
            pytest.fail(name + " did not raise")


def test_close_waits_for_a_running_recompute(own_db):
    db = distinct.open(own_db)
    db.relabel("demo", "mug_00", "cup")  # so that the recompute has work to do
    started, finished = threading.Event(), {}

    def work():
        started.set()
        finished["report"] = db.recompute()
        finished["at"] = time.monotonic()

    worker = threading.Thread(target=work)
    worker.start()
    started.wait()
    time.sleep(0.01)
    db.close()
    closed_at = time.monotonic()
    worker.join()
    assert finished["report"]["rows_ranked"] > 0
    assert closed_at >= finished["at"]  # the close waited for the call
    with pytest.raises(distinct.InvalidArgumentError, match="closed"):
        db.recompute()
    with distinct.open(own_db, read_only=True) as again:
        assert np.all(np.isfinite(again.region_scores("mug_00", scale=0.5)))


def stress(path, threads, seconds):
    """`threads` threads on one object for `seconds`: thread 0 writes, the others read."""
    db = distinct.open(path)
    stop = time.monotonic() + seconds
    errors, counts = [], [0] * threads
    classes = ["cup", "mug"]

    def writer():
        i = 0
        while time.monotonic() < stop:
            db.relabel("demo", "mug_00", classes[i % 2])
            db.recompute()
            counts[0] += 1
            i += 1

    def reader(t):
        calls = [
            lambda: db.query("SELECT count(*) FROM region_distinctions"),
            lambda: db.retrieve("chair_01", k=1, top=3),
            lambda: db.region_scores("cup_01", scale=0.5),
            lambda: db.mesh("cup_02"),
            lambda: db.meshes(),
            lambda: db.vertex_map("mug_01", scale=1.0, allow_stale=True),
        ]
        i = t
        while time.monotonic() < stop:
            try:
                calls[i % len(calls)]()
            except distinct.StaleError:
                pass  # read between a relabel and its recompute: the answer a reader should get
            counts[t] += 1
            i += 1

    def guarded(fn, *args):
        def run():
            try:
                fn(*args)
            except Exception as e:  # noqa: BLE001 (any other exception fails the test)
                errors.append(repr(e))
        return run

    pool = [threading.Thread(target=guarded(writer))]
    pool += [threading.Thread(target=guarded(reader, t)) for t in range(1, threads)]
    for th in pool:
        th.start()
    for th in pool:
        th.join()
    db.close()
    return errors, counts


@pytest.mark.parametrize("threads", [2, 4])
def test_one_object_under_threads(own_db, threads):
    errors, counts = stress(own_db, threads, STRESS_SECONDS)
    assert not errors, errors
    assert counts[0] >= 1 and all(c >= 1 for c in counts), counts
    # The file is sound and its last recompute fresh.
    with distinct.open(own_db, read_only=True) as db:
        assert db.query("PRAGMA integrity_check") == [("ok",)]
        s = db.region_scores("mug_00", scale=0.5)
        assert s.shape == (16,) and np.all(np.isfinite(s))
