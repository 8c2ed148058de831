# Reverse evidence offline (docs/retrieval.md "Reverse evidence"), the analysis behind
# RetrievalSettings::reverse_weight and reverse_gamma: each target region ranks every mesh by
# its stored profile; the query's place in that list (as a DCG gain) is averaged over the
# target's regions, weighted by their strict distinction (the query taken out of the
# database, exactly) to a power gamma, or uniformly. Prints the evidence alone as a ranking
# and fused with the default's distances, D / (1 + lam x evidence / its median), over a grid.
# Analysis by hand (python3-numpy; ~2 GB of memory per 1,000 meshes squared x 0.8):
#   distinct eval DB --k 3 --protocol strict --methods distinction --matrix P
#   python3 research/reverse_evidence.py DB P
import os, sqlite3, sys
import numpy as np
sys.path.insert(0, os.path.dirname(__file__))
from fusion_lib import load, mat, norm, scores

db, pre = sys.argv[1], sys.argv[2]
con = sqlite3.connect(db)
ids = [r[0] for r in con.execute("SELECT id FROM meshes ORDER BY id")]
names = [r[0] for r in con.execute("SELECT name FROM meshes ORDER BY id")]
row_of = {m: i for i, m in enumerate(ids)}
ev_names, lab = load(db, pre)
if ev_names != names:
    sys.exit("the matrix's meshes are not the database's in id order (every mesh classified?)")
n = len(ids)
S = con.execute("SELECT max(scale_index) + 1 FROM profiles").fetchone()[0]
Np = con.execute("SELECT length(distances) / 4 FROM profiles LIMIT 1").fetchone()[0]
P = np.full((S, n, Np, n), np.inf, dtype=np.float32)   # P[s, t, p, l]: region (t, p) to mesh l
for s, a, b, blob in con.execute("SELECT scale_index, mesh_id, target_id, distances FROM profiles"):
    P[s, row_of[a], :, row_of[b]] = np.frombuffer(blob, dtype=np.float32)
for t in range(n):
    P[:, t, :, t] = np.inf                                # a region does not rank its own mesh
g = np.concatenate([[1.0], 1.0 / np.log2(np.arange(2, n + 1))])   # dcg gain of place j
order = np.argsort(P, axis=3, kind='stable')              # by distance, ties by mesh index
pos = np.empty(P.shape, dtype=np.int16)
np.put_along_axis(pos, order, np.broadcast_to(np.arange(n, dtype=np.int16), P.shape), 3)
del order
L = lab.max() + 1
C = np.bincount(lab, minlength=L)[lab] - 1                 # class-mates of each mesh
cg = np.concatenate([[0], np.cumsum(g)])
def ideal(k): return np.where(k > 0, cg[np.minimum(k, n)], 1.0)
mates = (lab[None, :] == lab[:, None]); np.fill_diagonal(mates, False)
M = np.zeros(P.shape, dtype=np.float32)                   # 1 where place j holds a class-mate
np.put_along_axis(M, pos.astype(np.int64), np.broadcast_to(mates[None, :, None, :], P.shape).astype(np.float32), 3)
dcg_full = (M * g[None, None, None, :]).sum(3)
dg = np.concatenate([[0], g[:-1] - g[1:]])                # a class-mate moving up from place j
suf = np.cumsum((M * dg)[..., ::-1], axis=3)[..., ::-1]   # suf[..., k] = sum over j >= k
suf = np.concatenate([suf[..., 1:], np.zeros(suf.shape[:3] + (1,), np.float32)], axis=3)
del M
stored = np.full((S, n, Np), np.nan)
for m, p, s, v in con.execute("SELECT r.mesh_id, r.point_index, d.scale_index, d.value FROM distinctions d "
                              "JOIN regions r ON r.id = d.region_id"):
    if m in row_of: stored[s, row_of[m], p] = np.nan if v is None else v
full = dcg_full / ideal(C)[None, :, None]
print('largest |stored distinction - recomputed|:', np.nanmax(np.abs(stored - full)), flush=True)

def evidence(gamma, uniform):
    E = np.zeros((n, n))
    for q in range(n):
        pq = pos[:, :, :, q].astype(np.int64)             # q's place in every region's list
        gq = g[pq]
        same = (lab == lab[q])[None, :, None]
        shift = np.take_along_axis(suf, pq[..., None], 3)[..., 0]
        strict = (dcg_full - np.where(same, gq, 0) + shift) / ideal(C - (lab == lab[q]))[None, :, None]
        w = np.ones_like(strict) if uniform else np.clip(strict, 0, 1) ** gamma
        w[~(strict > 0)] = 0                              # unrankable with q out: no weight
        E[q] = (w * gq).sum((0, 2)) / np.maximum(w.sum((0, 2)), 1e-300)
        E[q, q] = 0
    return E

D = norm(mat(pre + '.distinction.K3.strict.f32', n))
for q in range(n): D[q, q] = 0
base = scores(D, lab)
rng = np.random.default_rng(0)
def show(tag, F):
    s = scores(F, lab); d = (s[:, 0] - base[:, 0]) * 100
    bs = [d[rng.integers(0, len(d), len(d))].mean() for _ in range(1000)]
    m = s.mean(0) * 100
    print(f'{tag:34s} NN {m[0]:5.1f} FT {m[1]:5.1f} ST {m[2]:5.1f} DCG {m[3]:5.1f}   NN - default '
          f'{d.mean():+.1f} [{np.percentile(bs, 2.5):+.1f}, {np.percentile(bs, 97.5):+.1f}]', flush=True)
show('the default (the matrix)', D)
for gamma, uniform in ((0, True), (2, False), (4, False), (8, False), (16, False)):
    tag = 'uniform weights' if uniform else f'distinction^{gamma}'
    E = evidence(gamma, uniform)
    show(tag + ', alone', -E)
    med = np.array([np.median(np.delete(E[q], q)) for q in range(n)])
    for lam in (0.25, 0.5, 1):
        show(f'  default / (1 + {lam} x evidence)', D / (1 + lam * E / np.where(med > 0, med, 1)[:, None]))
