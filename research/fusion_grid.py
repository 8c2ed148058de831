# The offline fusion grid behind the default (docs/retrieval.md "The query side and fusion"): reads the
# `distinct eval DB --k 1,3 --protocol strict --methods distinction,random,centroid --plain --matrix P`
# dumps and the two `--methods predicted --predicted-by dcg-z|class-margin --matrix P_<kind>` ones,
# and prints NN / FT / ST / DCG of each weighted sum. Analysis by hand (needs python3-numpy).
# Usage: python3 research/fusion_grid.py DB P
# After calibration (schema 12; docs/retrieval.md "Calibrated distances"), the weights again, on
# `eval DB --k 3 --protocol strict --methods distinction --centroid-weight 0 --predicted-weight 0
# --matrix P` and `eval DB --k 1 --protocol strict --methods centroid,predicted --matrix P`:
#        python3 research/fusion_grid.py DB P --calibrated [CLASSIFICATION]
import os, sys; sys.path.insert(0, os.path.dirname(__file__))
from fusion_lib import *
db, pre = sys.argv[1], sys.argv[2]
if len(sys.argv) > 3 and sys.argv[3] == '--calibrated':
    names, lab = load(db, pre, sys.argv[4] if len(sys.argv) > 4 else None)
    n = len(names)
    K3 = norm(mat(pre + '.distinction.K3.strict.f32', n))
    C = norm(mat(pre + '.centroid.K1.strict.f32', n))
    P = norm(mat(pre + '.predicted.K1.strict.f32', n))
    for wc in (0, 0.25, 0.5, 0.75, 1):
        for wp in (0.5, 0.75, 1, 1.5, 2):
            s = scores(K3 + wc * C + wp * P, lab).mean(0) * 100
            print(f"K3 + {wc} C + {wp} P  NN {s[0]:.1f} FT {s[1]:.1f} ST {s[2]:.1f} DCG {s[3]:.1f}", flush=True)
    sys.exit(0)
names, lab = load(db, pre + '')
n = len(names)
K3 = norm(mat(pre + '.distinction.K3.strict.f32', n))
R3 = norm(mat(pre + '.random.K3.strict.f32', n))
C = norm(mat(pre + '.centroid.K1.strict.f32', n))
Pz = norm(mat(pre + '_dcg-z.predicted.K1.strict.f32', n))
Pm = norm(mat(pre + '_class-margin.predicted.K1.strict.f32', n))
for D in (K3, R3):
    for q in range(n): D[q, q] = 0
def show(tag, D):
    s = scores(D, lab).mean(0) * 100
    print(f"{tag:40s} NN {s[0]:.1f} FT {s[1]:.1f} ST {s[2]:.1f} DCG {s[3]:.1f}", flush=True)
show('K3', K3); show('R3', R3)
for wc in (0, 0.5, 1):
    for P, pn in ((Pz, 'z'), (Pm, 'm')):
        for wp in (0.5, 1, 2):
            show(f'K3 + {wc} C + {wp} P{pn}', K3 + wc * C + wp * P)
            show(f'R3 + {wc} C + {wp} P{pn}', R3 + wc * C + wp * P)
