# Offline: does a descriptor metric learned on database A compare database B's regions better?
# (docs/retrieval.md "A learned metric", the table of how it was chosen.) Learns each map on
# A's descriptors (pairs mined as engine/descriptor/projection.cpp mines them: each sampled
# region with its nearest region in another mesh of its class, and its nearest region of
# another class), then on B at one scale: for each mesh's first 32 regions the distance to
# every other mesh (to its closest region), the mean DCG of those lists (each region's
# distinction with its own mesh left out) and the meshes ranked by the sum over the query's
# regions of each row over its median (NN / FT / ST / DCG, percent).
# Analysis by hand (python3-numpy), ~25 s per map on PSB.
# Usage: python3 research/metric_proxy.py A.db A_CLASSIFICATION B.db B_CLASSIFICATION SCALE_INDEX
#   e.g. ... shrec.db shrec07 psb.db train-present 2
import sqlite3, sys, time
import numpy as np

A, cla_a, B, cla_b, S = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4], int(sys.argv[5])
NQ = 32
rng = np.random.default_rng(1)


def load(db, cla, s):
    con = sqlite3.connect(db)
    mc = con.execute("select mesh_id, class from mesh_classes where classification = ? order by mesh_id", (cla,)).fetchall()
    if not mc:
        sys.exit(f"{db}: no classification '{cla}'")
    idx = {m: i for i, (m, _) in enumerate(mc)}
    _, lab = np.unique([c for _, c in mc], return_inverse=True)
    rows = con.execute("select r.mesh_id, d.value from descriptors d join regions r on r.id = d.region_id "
                       "where d.scale_index = ? order by r.mesh_id, r.point_index", (s,)).fetchall()
    rows = [r for r in rows if r[0] in idx]
    X = np.frombuffer(b''.join(r[1] for r in rows), dtype=np.float32).reshape(len(rows), -1)
    return X, np.array([idx[r[0]] for r in rows], dtype=np.int32), lab


def sqd(Q, X, xn):
    return np.maximum(xn[None, :] - 2.0 * (Q @ X.T) + (Q * Q).sum(1)[:, None], 0)


def mine(X, M, lab, n):
    xn = (X * X).sum(1); pos = []; neg = []
    pick = rng.choice(len(X), min(n, len(X)), replace=False)
    for b in range(0, len(pick), 1000):
        i = pick[b:b + 1000]; d = sqd(X[i], X, xn)
        same = lab[M][None, :] == lab[M[i]][:, None]; own = M[None, :] == M[i][:, None]
        pos.append(X[np.where(same & ~own, d, np.inf).argmin(1)] - X[i])
        neg.append(X[np.where(~same, d, np.inf).argmin(1)] - X[i])
    return np.concatenate(pos), np.concatenate(neg)


def cov(D):
    return (D.T @ D).astype(np.float64) / len(D)


def psd_sqrt(K, rank=0):
    w, V = np.linalg.eigh((K + K.T) / 2)
    keep = np.where(w > 0)[0][::-1]
    if rank: keep = keep[:rank]
    return (V[:, keep] * np.sqrt(w[keep])).astype(np.float32)


def kissme(Sp, Sn, ridge, rank=0):
    t = ridge * np.trace(Sp) / len(Sp); I = np.eye(len(Sp))
    return psd_sqrt(np.linalg.inv(Sp + t * I) - np.linalg.inv(Sn + t * I), rank)


def evaluate(X, M, lab, tag):
    t0 = time.time(); nm = M.max() + 1
    xn = (X * X).sum(1)
    qi = np.concatenate([np.where(M == m)[0][:NQ] for m in range(nm)])
    starts = np.r_[0, np.where(np.diff(M))[0] + 1]
    P = np.empty((len(qi), nm), np.float32)
    for b in range(0, len(qi), 2048):
        i = qi[b:b + 2048]
        P[b:b + len(i)] = np.minimum.reduceat(np.sqrt(sqd(X[i], X, xn)), starts, axis=1)
    qm = M[qi]; P[np.arange(len(qi)), qm] = np.inf
    gains = 1 / np.log2(np.arange(2, nm + 2))
    ideal = np.concatenate([[0], np.cumsum(gains)])
    rel = lab[np.argsort(P, 1)[:, :nm - 1]] == lab[qm][:, None]
    C = np.bincount(lab)[lab[qm]] - 1
    dcg = (rel * gains[:nm - 1]).sum(1) / np.maximum(ideal[C], 1e-9)
    Pn = P / np.nanmedian(np.where(np.isinf(P), np.nan, P), 1)[:, None]
    Pn[np.isinf(Pn)] = 0
    D = np.zeros((nm, nm)); np.add.at(D, qm, Pn)
    st = []
    for q in range(nm):
        c = (lab == lab[q]).sum() - 1
        if c < 1: continue
        d = D[q].copy(); d[q] = np.inf; r = lab[np.argsort(d, kind='stable')[:nm - 1]] == lab[q]
        st.append((r[0], r[:c].mean(), r[:2 * c].sum() / c, (r * gains[:nm - 1]).sum() / ideal[c]))
    st = np.mean(st, 0) * 100
    print(f'{tag:44s} region DCG {dcg.mean():.3f} | NN {st[0]:.1f} FT {st[1]:.1f} ST {st[2]:.1f} DCG {st[3]:.1f}'
          f'  ({time.time() - t0:.0f} s)', flush=True)


XB, MB, lB = load(B, cla_b, S)
XA, MA, lA = load(A, cla_a, S)
evaluate(XB, MB, lB, 'none (L2)')
Sx = np.cov(XA.T.astype(np.float64)); tx = np.trace(Sx) / len(Sx)
for r in (0.1, 1.0):
    evaluate(XB @ psd_sqrt(np.linalg.inv(Sx + r * tx * np.eye(len(Sx)))), MB, lB, f'PCA whitening, ridge {r}')
pos, neg = mine(XA, MA, lA, 8000)
Sp, Sn = cov(pos), cov(neg); tp = np.trace(Sp) / len(Sp)
evaluate(XB * np.sqrt(np.diag(Sn) / (np.diag(Sp) + 0.1 * tp)).astype(np.float32), MB, lB, 'per-dimension sqrt(var S- / var S+)')
for r in (0.1, 1.0):
    evaluate(XB @ psd_sqrt(np.linalg.inv(Sp + r * tp * np.eye(len(Sp)))), MB, lB, f'whitening by S+, ridge {r}')
for r in (0.1, 1.0, 3.0, 10.0):
    evaluate(XB @ kissme(Sp, Sn, r), MB, lB, f'KISSME, ridge {r}')
# One map for every scale: pairs of each scale (4,000 each, as learn-projection) pooled.
P, N = [], []
con = sqlite3.connect(A)
scales = len(con.execute("select scales from parameter_sets").fetchone()[0].strip('[]').split(','))
for s in range(scales):
    Xs, Ms, ls = load(A, cla_a, s); p, n_ = mine(Xs, Ms, ls, 4000); P.append(p); N.append(n_)
Sp, Sn = cov(np.concatenate(P)), cov(np.concatenate(N))
evaluate(XB @ kissme(Sp, Sn, 1.0), MB, lB, 'KISSME ridge 1, one map for all scales')
evaluate(XB @ kissme(Sp, Sn, 1.0, 128), MB, lB, 'the same, 128 dimensions kept')
