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
def store_layout(db, names):
    # A store's one parameter set as the scripts read it: (connection, parameter set id, scales,
    # points per mesh, meshes.id -> index in the dump's names).
    con = sqlite3.connect(db)
    ps, = con.execute("SELECT id FROM parameter_sets").fetchone()
    S = len(con.execute("SELECT DISTINCT scale_index FROM descriptors").fetchall())
    P = con.execute("SELECT max(point_index) + 1 FROM regions").fetchone()[0]
    at = {nm: i for i, nm in enumerate(names)}
    idx = {mid: at[nm] for mid, nm in con.execute("SELECT id, name FROM meshes") if nm in at}
    return con, ps, S, P, idx
def read_profiles(con, ps, S, P, idx):
    # prof[s, a, p, b]: point p of mesh a to the closest descriptor of mesh b at scale s (inf: a = b).
    n = len(idx)
    prof = np.full((S, n, P, n), np.inf, np.float32)
    for s, a, b, blob in con.execute("SELECT scale_index, mesh_id, target_id, distances FROM profiles WHERE parameter_set_id = ?", (ps,)):
        if a in idx and b in idx:
            prof[s, idx[a], :, idx[b]] = np.frombuffer(blob, np.float32)
    return prof
def class_margins(rows, q, lab):
    # rows: descriptors x n distances; each descriptor's class margin (engine/retrieval/predict.cpp),
    # 1 - d1 / d2 between its best and second-best class, mesh q left out.
    by_class = np.argsort(lab, kind='stable')
    starts = np.flatnonzero(np.r_[True, np.diff(lab[by_class]) != 0])
    r = rows.copy(); r[:, q] = np.inf
    cm = np.minimum.reduceat(r[:, by_class], starts, axis=1)
    two = np.partition(cm, 1, axis=1)[:, :2]
    d1, d2 = two[:, 0], two[:, 1]
    return np.where(np.isfinite(d2) & (d2 > 0), 1.0 - d1 / np.where(d2 > 0, d2, 1), 1.0)
