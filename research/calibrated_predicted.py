# The query side's `predicted` row with calibrated distances, offline (analysis only;
# docs/retrieval.md "Calibrated distances"). The default calibrates the K-point match: a
# correspondence's descriptor distance to a target region r is divided by o(r), r's distance to
# its nearest mesh of another class (the query left out: the second-nearest when the nearest is
# the query), times the scale's median of o. The predicted part (the query's 60 descriptors of
# highest class margin, each against every descriptor of every target) is not calibrated; this
# computes it with the same weights, from the stored descriptors and profiles, and fuses it as
# the default does: K3 / median + 0.5 centroid / median + w predicted / median.
# Inputs: the dumps of `eval DB --k 3 --protocol strict --methods distinction --centroid-weight 0
# --predicted-weight 0 --matrix P` and `eval DB --k 1 --protocol strict --methods
# centroid,predicted --matrix P` (fusion_grid.py --calibrated reads the same).
# Usage: python3 research/calibrated_predicted.py DB P CLASSIFICATION
import os, sys
import numpy as np
sys.path.insert(0, os.path.dirname(__file__))
from fusion_lib import class_margins, load, mat, norm, read_profiles, scores, store_layout

db, pre, cf = sys.argv[1:4]
names, lab = load(db, pre, cf)
n = len(names)
con, ps, S, P, idx = store_layout(db, names)
dim = 512
X = np.zeros((S, n, P, dim), np.float32)
for mid, p, s, blob in con.execute("SELECT r.mesh_id, r.point_index, d.scale_index, d.value FROM regions r "
                                   "JOIN descriptors d ON d.region_id = r.id WHERE r.parameter_set_id = ?", (ps,)):
    if mid in idx:
        X[s, idx[mid], p] = np.frombuffer(blob, np.float32)
prof = read_profiles(con, ps, S, P, idx)
print(f'{n} meshes, {P} points, {S} scales loaded', flush=True)

# Calibration weights per region (as Retriever::need_calibration): o1, o2 and the nearest's mesh.
other = lab[None, :] != lab[:, None]           # other[a, b]
w1 = np.ones((S, n, P), np.float32); w2 = np.ones((S, n, P), np.float32); a1 = np.full((S, n, P), -1)
for s in range(S):
    pr = np.where(other[:, None, :], prof[s], np.inf)  # n x P x n
    order = np.argsort(pr, axis=2)[:, :, :2]
    o1 = np.take_along_axis(pr, order[:, :, :1], 2)[:, :, 0]
    o2 = np.take_along_axis(pr, order[:, :, 1:2], 2)[:, :, 0]
    a1[s] = order[:, :, 0]
    med = np.median(o1[np.isfinite(o1)])
    wt = lambda o: np.where(np.isfinite(o), med / np.maximum(o, 1e-3 * med), 1.0).astype(np.float32)
    w1[s], w2[s] = wt(o1), wt(o2)
norms = (X.astype(np.float64) ** 2).sum(-1).astype(np.float32)  # S x n x P


def median_except(row, q):
    r = np.delete(row, q); r = r[np.isfinite(r)]
    m = np.median(r) if len(r) else 1.0
    return m if m > 0 else 1.0


plain = np.zeros((n, n)); calib = np.zeros((n, n)); calib_sel = np.zeros((n, n))
for q in range(n):
    rows = prof[:, q]                                    # S x P x n (stored, raw)
    m = class_margins(rows.reshape(S * P, n), q, lab)
    top = sorted(range(S * P), key=lambda k: (-m[k], k))[:60]  # ties by scale x P + point, as fusion.cpp
    chosen = [(k // P, k % P) for k in top]
    W = np.where(a1 == q, w2, w1)                        # the query left out of every o(r)
    cal_rows = {}
    for s in range(S):
        ps_ = [p for (ss, p) in chosen if ss == s]
        if not ps_:
            continue
        Q = X[s, q, ps_]                                  # m x dim
        Y = X[s].reshape(n * P, dim)
        d2 = (Q ** 2).sum(1)[:, None] + norms[s].reshape(-1)[None, :] - 2 * Q @ Y.T
        d = np.sqrt(np.maximum(d2, 0)).reshape(len(ps_), n, P)
        raw = d.min(2)
        cal = (d * W[s][None]).min(2)
        for k, p in enumerate(ps_):
            cal_rows[(s, p)] = (raw[k], cal[k])
    for (s, p) in chosen:
        raw, cal = cal_rows[(s, p)]
        raw = raw.copy(); cal = cal.copy(); raw[q] = np.inf; cal[q] = np.inf
        plain[q] += raw / median_except(raw, q)
        calib[q] += cal / median_except(cal, q)
    if q % 100 == 0:
        print(f'query {q}', flush=True)

stored = mat(pre + '.predicted.K1.strict.f32', n)
off = np.abs(np.where(np.isfinite(stored), stored, 0) - np.where(np.isfinite(plain), plain, 0))
np.fill_diagonal(off, 0)
print(f'the predicted row recomputed from descriptors against the stored dump: largest difference {off.max():.2e}')
fmt = lambda M: ' / '.join(f'{100 * x:.1f}' for x in scores(M, lab, e_measure=True).mean(0))
print('predicted, plain      ', fmt(plain))
print('predicted, calibrated ', fmt(calib))
K3 = norm(mat(pre + '.distinction.K3.strict.f32', n))
C = norm(mat(pre + '.centroid.K1.strict.f32', n))
base = scores(K3 + 0.5 * C + 1 * norm(plain), lab, e_measure=True)
print('the default (K3 + 0.5 C + 1 P)        ', fmt(K3 + 0.5 * C + norm(plain)))
rng = np.random.default_rng(1)
bidx = rng.integers(0, n, (2000, n))
for w in (0.5, 1, 1.5, 2):
    M = K3 + 0.5 * C + w * norm(calib)
    Sm = scores(M, lab, e_measure=True)
    dd = (Sm - base) * 100
    bs = dd[bidx].mean(1)
    ci = ' / '.join(f'{dd[:, k].mean():+.1f} [{np.percentile(bs[:, k], 2.5):+.1f}, {np.percentile(bs[:, k], 97.5):+.1f}]' for k in range(5))
    print(f'K3 + 0.5 C + {w} calibrated P   {fmt(M)}   minus the default: {ci}', flush=True)
