# Naive-Bayes nearest neighbour (Boiman, Shechtman and Irani, CVPR 2008: image-to-class
# distance) over the stored profiles, offline (docs/retrieval.md "Reverse evidence", the last
# rows): the query's score for class C is the sum over its regions (every scale and point) of
# the region's distance to C's nearest mesh (the query left out: the strict protocol), each
# region's row raw (each scale's sums divided by their median over classes), divided by its
# median, or that squared; the predicted class is the lowest. Its accuracy is the NN that
# grouping results by that class would give. Analysis by hand (python3-numpy).
# Usage: python3 research/nbnn.py DB CLASSIFICATION
import sqlite3, sys
import numpy as np

db, cla = sys.argv[1], sys.argv[2]
con = sqlite3.connect(db)
ids = [r[0] for r in con.execute("SELECT id FROM meshes ORDER BY id")]
names = [r[0] for r in con.execute("SELECT name FROM meshes ORDER BY id")]
row_of = {m: i for i, m in enumerate(ids)}
cls = dict(con.execute("SELECT mesh, class FROM mesh_classes WHERE classification = ?", (cla,)).fetchall())
if any(x not in cls for x in names):
    sys.exit(f"{db}: some meshes are not in classification {cla}")
_, lab = np.unique([cls[x] for x in names], return_inverse=True)
n, L = len(ids), lab.max() + 1
S = con.execute("SELECT max(scale_index) + 1 FROM profiles").fetchone()[0]
Np = con.execute("SELECT length(distances) / 4 FROM profiles LIMIT 1").fetchone()[0]
P = np.full((S, n, Np, n), np.inf, dtype=np.float32)   # P[s, t, p, l]: region (t, p) to mesh l
for s, a, b, blob in con.execute("SELECT scale_index, mesh_id, target_id, distances FROM profiles"):
    P[s, row_of[a], :, row_of[b]] = np.frombuffer(blob, dtype=np.float32)
right = {}
for q in range(n):
    R = P[:, q].astype(np.float64)                       # (S, Np, n): q's regions to every mesh
    R[..., q] = np.inf
    med = np.nanmedian(np.where(np.isinf(R), np.nan, R), axis=2)
    for key, T in (('raw', R), ('median', R / med[..., None]), ('median, squared', (R / med[..., None]) ** 2)):
        best = np.full((S, Np, L), np.inf)
        for c in range(L):
            members = np.where((lab == c) & (np.arange(n) != q))[0]
            if len(members): best[..., c] = T[..., members].min(axis=2)
        per_scale = best.sum(axis=1)                     # (S, L)
        if key == 'raw':
            per_scale = per_scale / np.array([np.median(v[np.isfinite(v)]) for v in per_scale])[:, None]
        right.setdefault(key, []).append(np.argmin(per_scale.sum(axis=0)) == lab[q])
for key, v in right.items():
    print(f'{key:16s} class right for {100 * np.mean(v):5.1f}% of {n} queries')
