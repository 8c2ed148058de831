#!/usr/bin/env python3
"""Agreement of two approximate runs with the exact one, per region, in one store
(docs/scale.md "Which index library"): for each run the mean |approx - exact| and Spearman
over the regions of one scale, and the paired difference of the two runs' absolute errors
with a 95% bootstrap interval over meshes (a mesh's regions resampled together: they share
its neighbours), 2,000 resamplings, seeded.

  research/ann_agreement.py DB SCALE_INDEX 'approx checks=1024 kmeans%' 'approx checks=16 ivfpq%'
"""
import random
import sqlite3
import sys


def ranks(v):
    order = sorted(range(len(v)), key=lambda i: v[i])
    r = [0.0] * len(v)
    i = 0
    while i < len(order):
        j = i
        while j + 1 < len(order) and v[order[j + 1]] == v[order[i]]:
            j += 1
        for t in range(i, j + 1):
            r[order[t]] = (i + j) / 2.0
        i = j + 1
    return r


def spearman(a, b):
    ra, rb = ranks(a), ranks(b)
    n = len(a)
    ma, mb = sum(ra) / n, sum(rb) / n
    cov = sum((x - ma) * (y - mb) for x, y in zip(ra, rb))
    va = sum((x - ma) ** 2 for x in ra)
    vb = sum((y - mb) ** 2 for y in rb)
    return cov / (va * vb) ** 0.5


def main():
    db, scale, a_like, b_like = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4]
    con = sqlite3.connect(db)

    def run(like):
        rows = con.execute("SELECT id, method FROM distinction_runs WHERE method LIKE ?", (like,)).fetchall()
        if len(rows) != 1:
            sys.exit(f"{db}: {len(rows)} runs match {like!r}")
        return rows[0]

    exact = run("exact")
    a, b = run(a_like), run(b_like)
    q = """SELECT g.mesh_id, e.value, x.value, y.value FROM distinctions e
           JOIN distinctions x ON x.region_id = e.region_id AND x.scale_index = e.scale_index AND x.run_id = ?
           JOIN distinctions y ON y.region_id = e.region_id AND y.scale_index = e.scale_index AND y.run_id = ?
           JOIN regions g ON g.id = e.region_id
           WHERE e.run_id = ? AND e.scale_index = ? AND e.value IS NOT NULL AND x.value IS NOT NULL AND y.value IS NOT NULL"""
    rows = con.execute(q, (a[0], b[0], exact[0], scale)).fetchall()
    if not rows:
        sys.exit(f"{db}: no region scored by all three runs at scale index {scale}")
    ex = [r[1] for r in rows]
    for name, col in ((a[1], 2), (b[1], 3)):
        ap = [r[col] for r in rows]
        mad = sum(abs(x - y) for x, y in zip(ex, ap)) / len(rows)
        print(f"{name}: mean |approx - exact| {mad:.4f}, Spearman {spearman(ex, ap):.4f} over {len(rows)} regions")
    by_mesh = {}
    for m, e, x, y in rows:
        by_mesh.setdefault(m, []).append(abs(y - e) - abs(x - e))
    meshes = list(by_mesh.values())
    def mean_of(groups):
        s = sum(sum(g) for g in groups)
        n = sum(len(g) for g in groups)
        return s / n
    rng = random.Random(1)
    boot = sorted(mean_of([meshes[rng.randrange(len(meshes))] for _ in meshes]) for _ in range(2000))
    print(f"second - first, |error| a region: {mean_of(meshes):+.4f} [{boot[49]:+.4f}, {boot[1949]:+.4f}] "
          f"(95% bootstrap over {len(meshes)} meshes; negative: the second is closer to exact)")


if __name__ == "__main__":
    main()
