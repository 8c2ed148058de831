# Variants of the query side's `predicted` part, offline from the stored profiles (analysis only;
# docs/retrieval.md "Calibrated distances"): how many of the query's descriptors of highest class
# margin are summed (the default 60), one descriptor per point (its best scale), and every
# descriptor weighted by its margin^g instead of a hard cut; each fused as the default is
# (K3 / median + 0.5 centroid / median + 1 predicted / median) and paired against it.
# Inputs: the dumps calibrated_predicted.py reads. Usage: python3 predicted_variants.py DB P CLASSIFICATION
import os, sqlite3, sys
import numpy as np
sys.path.insert(0, os.path.dirname(__file__))
from fusion_lib import load, mat, norm, scores

db, pre, cf = sys.argv[1:4]
names, lab = load(db, pre, cf)
n = len(names)
con = sqlite3.connect(db)
ps, = con.execute("SELECT id FROM parameter_sets").fetchone()
S = len(con.execute("SELECT DISTINCT scale_index FROM descriptors").fetchall())
P = con.execute("SELECT max(point_index) + 1 FROM regions").fetchone()[0]
idx = {mid: names.index(nm) for mid, nm in con.execute("SELECT id, name FROM meshes") if nm in names}
prof = np.full((n, S * P, n), np.inf, np.float32)  # prof[q, s * P + p, t]
for s, a, b, blob in con.execute("SELECT scale_index, mesh_id, target_id, distances FROM profiles WHERE parameter_set_id = ?", (ps,)):
    if a in idx and b in idx:
        prof[idx[a], s * P:(s + 1) * P, idx[b]] = np.frombuffer(blob, np.float32)
by_class = np.argsort(lab, kind='stable')
starts = np.flatnonzero(np.r_[True, np.diff(lab[by_class]) != 0])
K3 = norm(mat(pre + '.distinction.K3.strict.f32', n))
C = norm(mat(pre + '.centroid.K1.strict.f32', n))
variants = {f'top {m}': ('top', m) for m in (10, 20, 40, 60, 100, 150, 250, 512)}
variants.update({'top 60, one scale per point': ('point', 60), 'top 30, one scale per point': ('point', 30)})
variants.update({f'all, margin^{g} weights': ('weight', g) for g in (1, 2, 4, 8)})
rows = {k: np.zeros((n, n)) for k in variants}
for q in range(n):
    r = prof[q].copy(); r[:, q] = np.inf
    cm = np.minimum.reduceat(r[:, by_class], starts, axis=1)
    two = np.partition(cm, 1, axis=1)[:, :2]
    m = np.where(np.isfinite(two[:, 1]) & (two[:, 1] > 0), 1.0 - two[:, 0] / np.where(two[:, 1] > 0, two[:, 1], 1), 1.0)
    med = np.array([np.median(x[np.isfinite(x)]) for x in np.delete(r, q, axis=1)])
    med = np.where(med > 0, med, 1.0)
    unit = r / med[:, None]
    unit[:, q] = 0
    order = sorted(range(S * P), key=lambda k: (-m[k], k))
    for name, (kind, v) in variants.items():
        if kind == 'top':
            rows[name][q] = unit[order[:v]].sum(0)
        elif kind == 'point':
            seen, pick = set(), []
            for k in order:
                if k % P not in seen:
                    seen.add(k % P); pick.append(k)
                if len(pick) == v:
                    break
            rows[name][q] = unit[pick].sum(0)
        else:
            rows[name][q] = (np.maximum(m, 0)[:, None] ** v * unit).sum(0)
fmt = lambda M: ' / '.join(f'{100 * x:.1f}' for x in scores(M, lab, e_measure=True).mean(0))
base = scores(K3 + 0.5 * C + norm(rows['top 60']), lab, e_measure=True)
print('the default, recomputed:', fmt(K3 + 0.5 * C + norm(rows['top 60'])))
rng = np.random.default_rng(1)
bidx = rng.integers(0, n, (2000, n))
for name in variants:
    M = K3 + 0.5 * C + norm(rows[name])
    Sm = scores(M, lab, e_measure=True)
    d = (Sm - base) * 100
    bs = d[bidx].mean(1)
    ci = ' / '.join(f'{d[:, k].mean():+.1f} [{np.percentile(bs[:, k], 2.5):+.1f}, {np.percentile(bs[:, k], 97.5):+.1f}]' for k in range(5))
    print(f'{name:30s} alone {fmt(rows[name])}; fused {fmt(M)}; fused minus the default {ci}', flush=True)
