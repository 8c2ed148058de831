# Results grouped by class, offline (docs/retrieval.md "Reverse evidence", the last rows): each
# target's distance + lam x its class's score for the query, the mean of the m smallest
# distances to that class's members (the query left out), over an eval --matrix dump. With
# m = 1 the nearest neighbour is unchanged and whole classes move up behind it: retrieval
# becomes classification. Analysis by hand (python3-numpy).
# Usage: python3 research/class_grouping.py DB PREFIX (reads PREFIX.distinction.K3.strict.f32)
import os, sys
import numpy as np
sys.path.insert(0, os.path.dirname(__file__))
from fusion_lib import load, mat, norm, scores

db, pre = sys.argv[1], sys.argv[2]
names, lab = load(db, pre)
n = len(names); L = lab.max() + 1
D = norm(mat(pre + '.distinction.K3.strict.f32', n))
for q in range(n): D[q, q] = 0
def grouped(m, lam):
    out = D.copy()
    for q in range(n):
        d = D[q].copy(); d[q] = np.inf
        s = np.full(L, np.inf)
        for c in range(L):
            v = np.sort(d[lab == c]); v = v[np.isfinite(v)]
            if len(v): s[c] = v[:min(m, len(v))].mean()
        out[q] = D[q] + lam * s[lab]
    return out
def show(tag, F):
    m = scores(F, lab).mean(0) * 100
    print(f'{tag:24s} NN {m[0]:5.1f} FT {m[1]:5.1f} ST {m[2]:5.1f} DCG {m[3]:5.1f}', flush=True)
show('the matrix', D)
for m in (1, 3):
    for lam in (0.5, 1, 4):
        show(f'm = {m}, lam = {lam}', grouped(m, lam))
