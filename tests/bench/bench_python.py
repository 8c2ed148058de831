"""The Python module's reads at real size (issue 21): one scale of every descriptor into numpy
(Database.scale_descriptors) against the C++ call measured in the same run by bench_read, and
the per-call cost of region_scores / vertex_map against bench_read's per-mesh figures.
Medians of REPEATS.

    PYTHONPATH=build/python /usr/bin/python3 tests/bench/bench_python.py BUILD DB [REPEATS=5]
"""
import statistics
import subprocess
import sys
import time

import distinct

build, path = sys.argv[1], sys.argv[2]
repeats = int(sys.argv[3]) if len(sys.argv) > 3 else 5


def median_seconds(f):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


# The C++ figures first (same session, same warm cache): bench_read's bulk read per scale and
# its per-mesh reads.
out = subprocess.run([f"{build}/tests/bench_read", path, str(repeats)], capture_output=True, text=True, check=True).stdout
cxx_bulk, cxx_per_mesh = {}, {}
for line in out.splitlines():
    parts = line.split()
    if len(parts) == 7 and parts[-1].endswith("x"):
        cxx_bulk[float(parts[0])] = float(parts[3])
    elif "ms per mesh" in line:
        cxx_per_mesh[parts[0]] = float(parts[-4])

with distinct.open(path, read_only=True) as db:
    names = [m["name"] for m in db.meshes()]
    scales = db.regions(names[0])["scales"]
    print(f"{path}: {len(names)} meshes; medians of {repeats}")
    print(f"{'scale':>6} {'rows':>8} {'numpy s':>9} {'C++ s':>8} {'ratio':>7}")
    for scale in scales:
        values = db.scale_descriptors(scale)[0]
        py_s = median_seconds(lambda: db.scale_descriptors(scale))
        c = cxx_bulk.get(scale, float("nan"))
        print(f"{scale:>6g} {values.shape[0]:>8d} {py_s:>9.3f} {c:>8.3f} {py_s / c:>6.2f}x")
    for call in ("region_scores", "vertex_map"):
        f = getattr(db, call)
        try:
            f(names[0], scale=scales[0])
        except distinct.Error as e:
            print(f"{call}: {e}")
            continue
        per = median_seconds(lambda: [f(n, scale=scales[0]) for n in names]) / len(names)
        c = cxx_per_mesh.get(call, float("nan"))
        print(f"{call:14s} {per * 1e3:7.3f} ms per call from Python, {c:7.3f} ms in C++ ({per * 1e3 / c:.2f}x)")
