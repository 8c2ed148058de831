# Splits a PSB-format classification (.cla) into K folds for a nested evaluation of a learned
# metric (docs/retrieval.md "A metric learned on the database itself"): within every class the
# members are shuffled and dealt in turn to the folds, starting at a fold chosen at random per
# class, so a class of K or more members has members in every fold. For each fold i writes
# OUT_i.cla (its members: the queries it holds out) and OUT_i_train.cla (every other fold's:
# what a map for those queries may learn from), each the original hierarchy with only those
# members. A mesh not in a training file is unclassified there, so learn-projection neither
# samples nor mines it.
# Usage: python3 research/fold_cla.py IN.cla OUT_PREFIX [FOLDS=2] [SEED=1]
import os, random, sys
sys.path.insert(0, os.path.dirname(__file__))
from fusion_lib import read_cla

src, out = sys.argv[1], sys.argv[2]
k = int(sys.argv[3]) if len(sys.argv) > 3 else 2
rng = random.Random(int(sys.argv[4]) if len(sys.argv) > 4 else 1)
if k < 2:
    sys.exit('FOLDS must be at least 2')
classes = read_cla(src)
ncls = len(classes)
fold = {}  # model id -> fold
for name, parent, members in classes:
    m = members[:]
    rng.shuffle(m)
    first = rng.randrange(k)
    for i, x in enumerate(m):
        fold[x] = (i + first) % k
def write(path, keep):
    kept = [(name, parent, [x for x in members if keep(x)]) for name, parent, members in classes]
    total = sum(len(m) for _, _, m in kept)
    with open(path, 'w') as o:
        o.write(f'PSB 1\n{ncls} {total}\n\n')
        for name, parent, members in kept:
            o.write(f'{name} {parent} {len(members)}\n' + ''.join(x + '\n' for x in members) + '\n')
    return total
for f in range(k):
    held = write(f'{out}_{f + 1}.cla', lambda x: fold[x] == f)
    train = write(f'{out}_{f + 1}_train.cla', lambda x: fold[x] != f)
    print(f'fold {f + 1}: {held} held out ({out}_{f + 1}.cla), {train} to learn from ({out}_{f + 1}_train.cla)')
