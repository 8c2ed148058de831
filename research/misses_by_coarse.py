# Where the first result goes wrong (analysis only; docs/retrieval.md "What the selection adds, and
# where it stops"): of the queries whose nearest target is of another class, how many land in a
# class that a coarser classification of the same meshes groups with the query's (the PSB's
# coarse1/2/3 .cla files), against the chance that a wrong-class mesh drawn at random does.
# Usage: python3 research/misses_by_coarse.py DB PREFIX FILE CLASSIFICATION COARSE.cla [COARSE.cla ...]
#   (a .cla model id names the mesh of that name, or "m" + id as the PSB's file names do)
import os, sys
import numpy as np
sys.path.insert(0, os.path.dirname(__file__))
from fusion_lib import load, mat, read_cla

db, prefix, f, cf = sys.argv[1:5]
names, lab = load(db, prefix, cf)
n = len(names)
D = mat(f, n)
D = np.where(np.isnan(D), np.inf, D)
valid = [q for q in range(n) if (lab == lab[q]).sum() > 1]
first = {}
for q in valid:
    d = D[q].copy(); d[q] = np.inf
    first[q] = int(np.lexsort((np.arange(n), d))[0])
missed = [q for q in valid if lab[first[q]] != lab[q]]
print(f'{len(valid)} queries, {len(missed)} with a first result of another class (NN {100 * (1 - len(missed) / len(valid)):.1f})')
for path in sys.argv[5:]:
    coarse = {}
    classes = read_cla(path)
    for c, _, ids in classes:
        for i in ids:
            coarse[i] = coarse['m' + i] = c
    cc = np.array([coarse.get(nm, f'none:{nm}') for nm in names])
    same = sum(cc[first[q]] == cc[q] for q in missed)
    chance = np.mean([((cc == cc[q]) & (lab != lab[q])).sum() / (lab != lab[q]).sum() for q in missed])
    print(f'{os.path.basename(path)} ({len(classes)} classes): {same} of the {len(missed)} ({100 * same / len(missed):.0f}%) '
          f'in the query\'s coarse class (chance {100 * chance:.0f}%); NN counted by coarse class {100 * (1 - (len(missed) - same) / len(valid)):.1f}')
