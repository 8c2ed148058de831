# Merges the eval --matrix dumps of a K-fold nested evaluation (docs/retrieval.md "A metric
# learned on the database itself"): store i was described with a map learned on the other
# folds' labels, so the queries that map never saw take their rows from store i's dump. Which
# ones those are is the store's own record: the map's provenance (table projection_training,
# schema 17: the content of every mesh it was learned on); a query takes its row from the one
# store whose map was not learned on its content. Every dump must rank the same meshes (in any
# order); the output is in the first dump's order. Writes OUT.names.txt and OUT.f32, to
# compare with paired_matrices.py.
# Usage: python3 research/merge_folds.py OUT DB_1 PREFIX_1 FILE_1 [DB_2 PREFIX_2 FILE_2 ...]
import sqlite3, sys
import numpy as np

out, rest = sys.argv[1], sys.argv[2:]
if not rest or len(rest) % 3:
    sys.exit('give DB PREFIX FILE for every fold')
def unseen(db, names):
    """The names of the dump's meshes whose content the store's map was not learned on."""
    con = sqlite3.connect(f'file:{db}?mode=ro', uri=True)
    maps = con.execute("select count(*) from projections").fetchone()[0]
    if maps != 1:
        sys.exit(f'{db}: {maps} learned maps, not one')
    trained = {h for (h,) in con.execute("select content_hash from projection_training")}
    if not trained:
        sys.exit(f'{db}: no record of what its map was learned on (a store made before schema 17, '
                 'or a format-1 projection file): describe it again with this build')
    hash_of = dict(con.execute("select name, content_hash from meshes"))
    missing = [m for m in names if m not in hash_of]
    if missing:
        sys.exit(f'{db}: no mesh named {missing[0]!r} (the dump is of another store)')
    return {m for m in names if hash_of[m] not in trained}
names = None
M = None
for i in range(0, len(rest), 3):
    db, prefix, path = rest[i], rest[i + 1], rest[i + 2]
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
    held = unseen(db, names)
    rows = np.array([m in held for m in names])
    if np.any(rows & filled):
        sys.exit(f'{db}: a query is unseen by the maps of two folds')
    M[rows] = D[rows]
    filled |= rows
    print(f'{rows.sum()} rows from {path}')
if not filled.all():
    sys.exit(f'{n - filled.sum()} of {n} queries were seen by every fold\'s map')
M.tofile(out + '.f32')
open(out + '.names.txt', 'w').write(''.join(m + '\n' for m in names))
print(f'wrote {out}.f32 ({n} queries)')
