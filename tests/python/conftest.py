"""Fixtures of the Python tests (run by ctest: python_tests; docs/testing.md "Tests").

DISTINCT_CLI names the `distinct` executable of the same build; PYTHONPATH holds build/python.
"""
import os
import subprocess

import pytest

import distinct

CLI = os.environ.get("DISTINCT_CLI", "distinct")


def cli(*args):
    """Runs the CLI, returns its standard output; fails the test on a non-zero exit."""
    run = subprocess.run([CLI, *map(str, args)], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    return run.stdout


@pytest.fixture(scope="session")
def demo(tmp_path_factory):
    """A small classified database (6 classes x 3 meshes, 16 regions, 2 scales), recomputed
    through the module, and the directory of its meshes."""
    root = tmp_path_factory.mktemp("demo")
    cli("generate", "--database", root / "gen", "--per-class", 3, "--seed", 5)
    classes = {}
    for line in (root / "gen" / "classes.txt").read_text().splitlines():
        name, cls = line.split()
        classes[name] = cls
    path = str(root / "demo.db")
    with distinct.open(path, create=True) as db:
        report = db.ingest([str(root / "gen" / "meshes")], points=16, scales=[0.5, 1.0])
        assert report["added"] == 18 and not report["failures"]
        assert db.classify("demo", classes)["assigned"] == 18
        assert db.recompute()["scores"] == 18 * 16 * 2
    return {"path": path, "meshes": root / "gen" / "meshes", "classes": classes, "root": root}
