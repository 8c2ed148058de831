# Offline fusion grid over eval --matrix dumps (analysis only; the product does it in C++).
import numpy as np, sqlite3, sys, itertools
def load(db, prefix, classification=None):
    names = open(prefix + '.names.txt').read().split('\n')[:-1]
    con = sqlite3.connect(db)
    if classification is None:
        found = [r[0] for r in con.execute("select distinct classification from mesh_classes")]
        if len(found) != 1:
            sys.exit(f"{db} has classifications {found}: name the one the dump used")
        classification = found[0]
    cls = dict(con.execute("select mesh, class from mesh_classes where classification = ?", (classification,)).fetchall())
    lab = np.array([hash(cls[n]) for n in names])
    _, lab = np.unique(lab, return_inverse=True)
    return names, lab
def read_cla(path):
    # A PSB 1 classification: [(class, parent, [model ids])] in file order.
    tok = open(path).read().split()
    if tok[:2] != ['PSB', '1']:
        sys.exit(f'{path}: not a PSB 1 classification')
    pos, classes = 4, []
    for _ in range(int(tok[2])):
        name, parent, count = tok[pos], tok[pos + 1], int(tok[pos + 2])
        classes.append((name, parent, tok[pos + 3:pos + 3 + count]))
        pos += 3 + count
    return classes
def mat(path, n):
    return np.fromfile(path, dtype=np.float32).reshape(n, n).astype(np.float64)
def scores(D, lab, e_measure=False):
    # Per query NN, FT, ST, DCG (and with e_measure: NN, FT, ST, E, DCG), as engine/retrieval/metrics.cpp.
    n = len(lab); out = []
    gains = np.concatenate([[1.0], 1.0 / np.log2(np.arange(2, n + 1))])
    for q in range(n):
        C = (lab == lab[q]).sum() - 1
        if C < 1: continue
        d = D[q].copy(); d[q] = np.inf
        d = np.where(np.isnan(d), np.inf, d)
        order = np.lexsort((np.arange(n), d))
        order = order[order != q]
        rel = (lab[order] == lab[q]).astype(float)
        nn = rel[0]; ft = rel[:C].sum() / C; st = rel[:min(2 * C, n - 1)].sum() / C
        dcg = (rel * gains[:n - 1]).sum() / gains[:C].sum()
        k = min(32, n - 1); e = 2 * rel[:k].sum() / (k + C)
        out.append((nn, ft, st, e, dcg) if e_measure else (nn, ft, st, dcg))
    return np.array(out)
def norm(D):
    D = D.copy(); n = D.shape[0]
    for q in range(n):
        r = np.delete(D[q], q); r = r[np.isfinite(r)]
        m = np.median(r) if len(r) else 1.0
        D[q] /= (m if m > 0 else 1.0)
    return D
