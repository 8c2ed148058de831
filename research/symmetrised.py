# The K = 3 distance symmetrised with the target's own match to the query, offline: NOT a method
# a user can have (row t matches the query's stored distinctive regions, chosen by its class),
# kept to show the size of that leak
# (docs/retrieval.md "Reverse evidence", the last rows): D + lam D^T (each row divided by its
# median first; row t of an `eval --matrix` dump is t as the query, the query among its
# targets), and the two lists' ranks summed. Analysis by hand (python3-numpy).
# Usage: python3 research/symmetrised.py DB PREFIX [CLASSIFICATION] (reads PREFIX.distinction.K3.strict.f32)
import os, sys
import numpy as np
sys.path.insert(0, os.path.dirname(__file__))
from fusion_lib import load, mat, norm, scores

db, pre = sys.argv[1], sys.argv[2]
names, lab = load(db, pre, sys.argv[3] if len(sys.argv) > 3 else None)
n = len(names)
D = norm(mat(pre + '.distinction.K3.strict.f32', n))
for q in range(n): D[q, q] = np.inf
def show(tag, F):
    m = scores(F, lab).mean(0) * 100
    print(f'{tag:28s} NN {m[0]:5.1f} FT {m[1]:5.1f} ST {m[2]:5.1f} DCG {m[3]:5.1f}', flush=True)
show('the matrix', D)
for lam in (0.25, 0.5, 1.0):
    show(f'D + {lam} D^T', D + lam * D.T)
R = np.argsort(np.argsort(np.where(np.isfinite(D), D, 1e30), axis=1, kind='stable'), axis=1).astype(float)
for lam in (0.25, 0.5, 1.0):
    show(f'rank + {lam} rank^T', R + lam * R.T)
