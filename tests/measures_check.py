"""Independent check of the graph measures (numpy only), run by tests/eval.rs.

Usage: python3 tests/measures_check.py cases.json
Each case holds directed 0/1 matrices g (prediction) and h (ground truth) of their own sizes,
the vertex pairs [g vertex or null, h vertex or null] of the union, and the Rust values of the
three measures. The conventions are the ones src/eval/measures.rs documents (NOTES 6): Cheeger
on each graph's own vertices; each graph's projector on its own vertices, extended with zeros
to the union, normalised by sqrt(|V(h)|) (1 when h is empty); Naive over the union matrices;
isolated vertices get a self-loop, fewer than two vertices give lambda_2 = 1 and a zero
projection, the projection covers the whole eigenspace of the second smallest Laplacian
eigenvalue.
"""
import json
import sys

import numpy as np


def undirected(m):
    a = np.array(m, dtype=float).reshape(len(m), len(m))
    if a.size == 0:
        return a
    a = ((a + a.T) > 0).astype(float)
    np.fill_diagonal(a, 0.0)
    return a


def normalised(a):
    a = a.copy()
    for i in range(a.shape[0]):
        if a[i].sum() == 0:
            a[i, i] = 1.0
    d = a.sum(axis=1)
    return a / np.sqrt(np.outer(d, d))


def lambda2(a):
    if a.shape[0] < 2:
        return 1.0
    # Eigenvalues of the random walk D^-1 A directly (not the symmetric form).
    a = a.copy()
    for i in range(a.shape[0]):
        if a[i].sum() == 0:
            a[i, i] = 1.0
    p = a / a.sum(axis=1, keepdims=True)
    ev = np.sort(np.real(np.linalg.eigvals(p)))[::-1]
    # The same snapping as the Rust code: a disconnected graph has lambda_2 = 1 exactly.
    return 1.0 if abs(1.0 - ev[1]) < 1e-10 else ev[1]


def cheeger(g, h):
    def bounds(a):
        l2 = min(max(lambda2(a), -1.0), 1.0)
        return (1 - l2) / 2, np.sqrt(max(2 - 2 * l2, 0.0))
    lg, ug = bounds(g)
    lh, uh = bounds(h)
    return abs((ug - lg) - (uh - lh))


def projection(a):
    n = a.shape[0]
    if n < 2:
        return np.zeros((n, n))
    lap = np.eye(n) - normalised(a)
    w, v = np.linalg.eigh(lap)
    mu2 = w[1]
    keep = np.abs(w - mu2) <= max(1e-9, 1e-7 * abs(mu2))
    u = v[:, keep]
    return u @ u.T


def extend(p, side):
    """The projector p of one graph over the union: entry (k, l) is p[side[k], side[l]]."""
    n = len(side)
    out = np.zeros((n, n))
    for k, a in enumerate(side):
        for l, b in enumerate(side):
            if a is not None and b is not None:
                out[k, l] = p[a, b]
    return out


def spectral(g, h, pairs):
    pg = extend(projection(g), [x[0] for x in pairs])
    ph = extend(projection(h), [x[1] for x in pairs])
    return np.linalg.norm(pg - ph) / np.sqrt(max(h.shape[0], 1))


def union(m, side):
    n = len(side)
    out = np.zeros((n, n), dtype=bool)
    for k, a in enumerate(side):
        for l, b in enumerate(side):
            if a is not None and b is not None:
                out[k, l] = m[a][b] > 0
    return out


def naive(g, h):
    g = np.asarray(g, dtype=bool)
    h = np.asarray(h, dtype=bool)
    union = np.logical_or(g, h).sum()
    return 0.0 if union == 0 else np.logical_xor(g, h).sum() / union


def main():
    cases = json.load(open(sys.argv[1]))
    bad = 0
    for k, c in enumerate(cases):
        ug, uh = undirected(c["g"]), undirected(c["h"])
        pairs = c["pairs"]
        mg = union(c["g"], [x[0] for x in pairs])
        mh = union(c["h"], [x[1] for x in pairs])
        mine = {"cheeger": cheeger(ug, uh), "spectral": spectral(ug, uh, pairs), "naive": naive(mg, mh)}
        for name, value in mine.items():
            if abs(value - c[name]) > 1e-9:
                bad += 1
                print(f"case {k} ({len(c['g'])} vertices): {name} numpy {value!r}, rust {c[name]!r}")
    if bad:
        print(f"{bad} disagreements")
        sys.exit(1)
    print(f"{len(cases)} cases agree")


main()
