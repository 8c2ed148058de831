# Hubness reduction of eval --matrix dumps, offline (analysis only; docs/retrieval.md
# "Hubs: a target near every query"). A hub is a target close to many queries whatever their
# class; it takes the first place of lists it does not belong in. Two standard corrections,
# both free of labels:
#   local scaling (Zelnik-Manor and Perona, NIPS 2004; Jegou et al., CVPR 2007, the contextual
#     dissimilarity measure): d'(q, t) = d(q, t) / sigma_t^a, sigma_t the distance of t's k-th
#     nearest mesh;
#   mutual proximity (Schnitzer, Flexer, Schedl and Widmer, JMLR 2012), empirical: d'(q, t) =
#     1 - P(d(q, .) > d(q, t)) P(d(., t) > d(q, t)), each probability over the other meshes.
# t's neighbourhood is read from its row of the dump (t as the query: "row") or its column
# (the other queries' distances to t: "col"). Strict: every quantity about t leaves the query
# out (its entry is skipped and the next one taken), so nothing of q's own distances enters t's
# correction.
# Last, a vote for the first result: the class with the most weight among the query's top m
# targets (weights exp(-5 (d / d_1 - 1)), d_1 the nearest's distance) gives the first result,
# its best-ranked member; the NN rate of that choice is printed for m = 3, 5, 10.
# Usage: python3 research/hubness.py DB PREFIX FILE [CLASSIFICATION]
import os, sys
import numpy as np
sys.path.insert(0, os.path.dirname(__file__))
from fusion_lib import load, mat, scores


def sigma(N, k):
    # sig[q, t]: the k-th smallest of N[t, u] over u != t, q (N's rows: t's neighbourhood).
    n = N.shape[0]
    S = N.copy()
    np.fill_diagonal(S, np.inf)
    srt = np.sort(S, axis=1)
    kth, next_ = srt[:, k - 1], srt[:, k]
    # q among t's k nearest: t's k-th without q is its (k+1)-th.
    inside = S <= kth[:, None]          # inside[t, q]
    sig = np.where(inside, next_[:, None], kth[:, None])  # [t, q]
    return sig.T                         # [q, t]


def mutual_proximity(D, N):
    # N's row t is t's neighbourhood; P(N[t, u] > D[q, t]) over u != t, q.
    n = D.shape[0]
    S = N.copy()
    np.fill_diagonal(S, np.inf)
    srt = np.sort(S, axis=1)             # inf (the diagonal) last
    out = np.empty_like(D)
    Dq = D.copy()
    np.fill_diagonal(Dq, np.inf)
    for q in range(n):
        x = D[q]                          # x[t] = d(q, t)
        # t side: how many of t's n - 1 entries exceed x[t], less q's own entry if it does
        greater = (n - 1) - np.array([np.searchsorted(srt[t, :n - 1], x[t], side='right') for t in range(n)])
        greater = greater - (S[np.arange(n), q] > x)
        pt = greater / (n - 2)
        # q side: the fraction of q's other targets farther than t
        row = np.sort(Dq[q, np.arange(n) != q])
        pq = ((n - 1) - np.searchsorted(row, x, side='right')) / (n - 2)
        out[q] = 1 - pq * pt
    return out


def main():
    db, prefix, f = sys.argv[1:4]
    cf = sys.argv[4] if len(sys.argv) > 4 else None
    names, lab = load(db, prefix, cf)
    n = len(names)
    D = mat(f, n)
    D = np.where(np.isfinite(D), D, np.nanmax(D[np.isfinite(D)]) * 10)
    base = scores(D, lab, e_measure=True)
    fmt = lambda S: ' / '.join(f'{100 * x:.1f}' for x in S.mean(0))
    print(f'n = {n}; the dump: NN / FT / ST / E / DCG {fmt(base)}')
    rng = np.random.default_rng(1)
    idx = rng.integers(0, n, (2000, n))
    def report(label, M):
        S = scores(M, lab, e_measure=True)
        d = (S - base) * 100
        bs = d[idx].mean(1)
        ci = ' / '.join(f'{d[:, k].mean():+.1f} [{np.percentile(bs[:, k], 2.5):+.1f}, {np.percentile(bs[:, k], 97.5):+.1f}]'
                        for k in range(5))
        print(f'{label:28s} {fmt(S)}   minus the dump: {ci}', flush=True)
    views = {'row': D, 'col': D.T.copy()}
    for view, N in views.items():
        for k in (5, 10, 20):
            sig = sigma(N, k)
            for a in (0.5, 1.0):
                report(f'local scaling {view} k={k} a={a}', D / sig ** a)
        report(f'mutual proximity {view}', mutual_proximity(D, N))
    valid = [q for q in range(n) if (lab == lab[q]).sum() > 1]
    for m in (3, 5, 10):
        hit = 0
        for q in valid:
            d = D[q].copy(); d[q] = np.inf
            top = np.lexsort((np.arange(n), d))[:m]
            w = np.exp(-5 * (d[top] / d[top[0]] - 1))
            votes = {}
            for j, t in enumerate(top):
                votes.setdefault(lab[t], [0.0, j])[0] += w[j]
            best = max(votes, key=lambda c: (votes[c][0], -votes[c][1]))
            hit += best == lab[q]
        print(f'first result by a vote of the top {m}: NN {100 * hit / len(valid):.1f}')


if __name__ == '__main__':
    main()
