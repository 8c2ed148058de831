# Variants of the query side's `predicted` part, offline from the stored profiles (analysis only;
# docs/retrieval.md "Calibrated distances"): how many of the query's descriptors of highest class
# margin are summed (the default 60), one descriptor per point (its best scale), and every
# descriptor weighted by its margin^g instead of a hard cut; each fused as the default is
# (K3 / median + 0.5 centroid / median + 1 predicted / median) and paired against it.
# Inputs: the dumps calibrated_predicted.py reads. Usage: python3 predicted_variants.py DB P CLASSIFICATION
import os, sys
import numpy as np
sys.path.insert(0, os.path.dirname(__file__))
from fusion_lib import class_margins, load, mat, norm, read_profiles, scores, store_layout

db, pre, cf = sys.argv[1:4]
names, lab = load(db, pre, cf)
n = len(names)
con, ps, S, P, idx = store_layout(db, names)
prof = read_profiles(con, ps, S, P, idx)
K3 = norm(mat(pre + '.distinction.K3.strict.f32', n))
C = norm(mat(pre + '.centroid.K1.strict.f32', n))
variants = {f'top {m}': ('top', m) for m in (10, 20, 40, 60, 100, 150, 250, 512)}
variants.update({'top 60, one scale per point': ('point', 60), 'top 30, one scale per point': ('point', 30)})
variants.update({f'all, margin^{g} weights': ('weight', g) for g in (1, 2, 4, 8)})
rows = {k: np.zeros((n, n)) for k in variants}
for q in range(n):
    r = prof[:, q].reshape(S * P, n).copy(); r[:, q] = np.inf  # row s * P + p: its scale-s point p
    m = class_margins(r, q, lab)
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
