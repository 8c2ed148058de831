# Merges the eval --matrix dumps of a K-fold nested evaluation (docs/retrieval.md "A metric
# learned on the database itself"): store i was described with the map learned on
# OUT_i_train.cla (fold_cla.py), so the queries of fold i (OUT_i.cla) take their rows from
# store i's dump, the only one whose map never saw them. Every dump must rank the same meshes
# (in any order); the output is in the first dump's order. Writes OUT.names.txt and OUT.f32,
# to compare with paired_matrices.py.
# Usage: python3 tests/bench/analysis/merge_folds.py OUT FOLD_1.cla PREFIX_1 FILE_1 [FOLD_2.cla PREFIX_2 FILE_2 ...]
import os, sys
import numpy as np
sys.path.insert(0, os.path.dirname(__file__))
from fusion_lib import read_cla

out, rest = sys.argv[1], sys.argv[2:]
if not rest or len(rest) % 3:
    sys.exit('give FOLD.cla PREFIX FILE for every fold')
def members(cla):
    return {x for _, _, ids in read_cla(cla) for x in ids}
def model_id(name):  # m1298 -> 1298 (PSB), 1 -> 1 (SHREC): classify's rule (engine/store/classify.cpp)
    return name[1:] if name[:1] == 'm' and name[1:].isdigit() else name
names = None
M = None
for i in range(0, len(rest), 3):
    held, prefix, path = members(rest[i]), rest[i + 1], rest[i + 2]
    these = open(prefix + '.names.txt').read().split('\n')[:-1]
    if names is None:
        names, n = these, len(these)
        M = np.zeros((n, n), dtype=np.float32)
        filled = np.zeros(n, dtype=bool)
    elif sorted(these) != sorted(names):
        sys.exit(f'{prefix}: ranks other meshes than the first dump')
    D = np.fromfile(path, dtype=np.float32).reshape(n, n)
    at = {m: j for j, m in enumerate(these)}
    perm = np.array([at[m] for m in names])
    D = D[np.ix_(perm, perm)]
    rows = np.array([model_id(m) in held for m in names])
    if np.any(rows & filled):
        sys.exit(f'{rest[i]}: a query is held out by two folds')
    M[rows] = D[rows]
    filled |= rows
    print(f'{rows.sum()} rows from {path}')
if not filled.all():
    sys.exit(f'{n - filled.sum()} of {n} queries are in no fold')
M.tofile(out + '.f32')
open(out + '.names.txt', 'w').write(''.join(m + '\n' for m in names))
print(f'wrote {out}.f32 ({n} queries)')
