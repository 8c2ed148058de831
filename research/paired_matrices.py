# Two eval --matrix dumps of the same database compared per query (docs/retrieval.md): the
# mean difference B - A of NN / FT / ST / E / DCG in points with its 95% bootstrap interval
# (2,000 resamplings of the queries) and how many queries are better / worse. The dumps may
# list the same meshes in another order (two stores of the same files): B is put in A's.
# Either file may be a comma-separated list of dumps of the same prefix (random selection's
# seeds, one eval --seed each): the per-query statistics are then averaged over them.
# Usage: python3 research/paired_matrices.py DB PREFIX_A FILE_A PREFIX_B FILE_B [CLASSIFICATION]
#   e.g. ... shrec.db /tmp/a /tmp/a.distinction.K3.strict.f32 /tmp/b /tmp/b.distinction.K3.strict.f32
import os, sys
import numpy as np
sys.path.insert(0, os.path.dirname(__file__))
from fusion_lib import load, mat, scores

db, pa, fa, pb, fb = sys.argv[1:6]
cf = sys.argv[6] if len(sys.argv) > 6 else None
names_a, lab = load(db, pa, cf)
names_b, _ = load(db, pb, cf)
if sorted(names_a) != sorted(names_b):
    sys.exit("the two dumps rank different meshes")
n = len(names_a)
def mean_scores(files, names):
    out = []
    for f in files.split(','):
        M = mat(f, n)
        if names != names_a:  # two stores of the same meshes (e.g. one described with a projection): in A's order
            at = {m: i for i, m in enumerate(names)}
            perm = np.array([at[m] for m in names_a])
            M = M[np.ix_(perm, perm)]
        out.append(scores(M, lab, e_measure=True))
    return np.mean(out, axis=0)
A = mean_scores(fa, names_a)
B = mean_scores(fb, names_b)
for label, S in (('A', A), ('B', B)):
    print(f'{label}: NN / FT / ST / E / DCG ' + ' / '.join(f'{100 * x:.1f}' for x in S.mean(0)))
rng = np.random.default_rng(1)
idx = rng.integers(0, len(A), (2000, len(A)))
for k, name in enumerate(('NN', 'FT', 'ST', 'E', 'DCG')):
    d = (B[:, k] - A[:, k]) * 100
    bs = d[idx].mean(1)
    print(f'{name:4s} {d.mean():+.1f} [{np.percentile(bs, 2.5):+.1f}, {np.percentile(bs, 97.5):+.1f}]'
          f'  ({(d > 1e-9).sum()} better / {(d < -1e-9).sum()} worse of {len(d)})')
