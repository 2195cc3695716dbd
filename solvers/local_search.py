"""MTSP local search (after Lacomme, Prins and Sevaux 2006): numba kernels with O(1) move deltas.

Routes live in a padded array ``R: (A, n+2)`` (route ``r`` is ``R[r, 0..cnt[r]+1]``, with
``R[r, 0] = starts[r]`` and ``R[r, cnt[r]+1] = 0``), tour lengths in ``L: (A,)`` and prefix lengths
in ``P: (A, n+2)`` (``P[r, k]`` = ``offsets[r]`` plus the distance from the start to position ``k``
along route ``r``). A fresh plan starts every route at the depot (row 0) with no offset; a re-plan
(:class:`momtsp_env.Residual`) starts each at its robot's own row of an augmented distance matrix,
whose first ``n+1`` rows are the nodes; no move ever changes position 0. The failed robots' part
``base = (total, longest)`` enters (f1, f2). Distances must be symmetric (every
:class:`momtsp_env.Instance` and every residual matrix is).

Moves, each with a pure ``delta_*`` function returning the new lengths of the routes it touches:

- ``two_opt``: reverse ``R[r, i..j]`` (intra-route 2-opt);
- ``or_opt``: move a segment of 1-3 nodes elsewhere in its route, either orientation;
- ``relocate``: move one node to another route (an idle agent can be opened this way);
- ``swap``: exchange two nodes of different routes;
- ``two_opt_star``: exchange the tails of two routes.

Candidate moves are granular: a move is tried only if it makes a node adjacent to one of its
``k`` nearest neighbours (plus moves next to the depot and into an idle agent), which cuts a full
scan from O(n^2) to O(nk) evaluations.

The driver applies them first-improvement on a scalarisation ``g`` of (f1, f2) for a given weight
vector (weighted sum or Tchebycheff, objectives shifted by ``ideal`` and divided by ``scale``),
moves that leave ``g`` unchanged but Pareto-improve (f1, f2) are accepted too, for at most
``max_steps`` improving moves or until no dirty node is left (a local optimum of the granular
neighbourhoods).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from .encoding import decode_into, encode_into

__all__ = [
    "improve",
    "search_rows",
    "kernel_array",
    "WEIGHTED_SUM",
    "TCHEBYCHEFF",
    "SCALARIZATIONS",
    "local_search",
    "local_search_population",
    "fresh_origin",
    "residual_origin",
    "routes_state",
    "recompute",
    "neighbor_lists",
    "delta_two_opt",
    "delta_or_opt",
    "delta_relocate",
    "delta_swap",
    "delta_two_opt_star",
    "apply_two_opt",
    "apply_or_opt",
    "apply_relocate",
    "apply_swap",
    "apply_two_opt_star",
]

WEIGHTED_SUM = 0
TCHEBYCHEFF = 1
SCALARIZATIONS = {"weighted_sum": WEIGHTED_SUM, "tchebycheff": TCHEBYCHEFF}
_TOL = 1e-10
#: the tolerance grows with the values compared past |value| = 100 (_TOL / _REL): a move "improves" by more
#: than float64 rounding of its delta can fake (at coordinates of 1e9 rounding alone made moves cycle)
_REL = 1e-12


# -- state ------------------------------------------------------------------------------------
# A state is the tuple S = (R, cnt, L, P, pr, pi): routes, sizes, lengths, prefix lengths, and for
# every node its route pr[v] and position pi[v] (pr[0] = pi[0] = -1: the depot is everywhere).


@nb.njit(cache=True, inline="always")
def recompute(S, dist, r):
    """Recompute prefix lengths, length and node positions of route ``r`` (O(route size))."""
    R, cnt, L, P, pr, pi = S
    for k in range(1, cnt[r] + 2):
        P[r, k] = P[r, k - 1] + dist[R[r, k - 1], R[r, k]]
    L[r] = P[r, cnt[r] + 1]
    for k in range(1, cnt[r] + 1):
        pr[R[r, k]] = r
        pi[R[r, k]] = k


@nb.njit(cache=True)
def routes_state(x, dist, n, a, starts, offsets):
    """Decode permutation ``x`` into a state ``(R, cnt, L, P, pr, pi)``; route ``r`` starts at row
    ``starts[r]`` of ``dist`` with ``offsets[r]`` travelled (``P[r, 0]``, kept by every move)."""
    R = np.zeros((a, n + 2), dtype=np.int64)
    cnt = np.zeros(a, dtype=np.int64)
    decode_into(x, n, R, cnt, starts)
    pr = np.full(n + 1, -1, dtype=np.int64)
    pi = np.full(n + 1, -1, dtype=np.int64)
    P = np.zeros((a, n + 2))
    P[:, 0] = offsets
    S = (R, cnt, np.zeros(a), P, pr, pi)
    for r in range(a):
        recompute(S, dist, r)
    return S


def neighbor_lists(dist: np.ndarray, k: int) -> np.ndarray:
    """The ``k`` nearest other nodes of every node, ``(n+1, k)`` int64 (row 0, the depot, unused), from
    the node part ``dist: (n+1, n+1)`` of the distances."""
    n = dist.shape[0] - 1
    k = max(1, min(k, n - 1)) if n > 1 else 1
    if n == 1:
        return np.ones((2, 1), dtype=np.int64)
    d = dist[:, 1:].copy()
    d[np.arange(1, n + 1), np.arange(n)] = np.inf  # not oneself
    # O(n^2): each row's k-th smallest distance by partition, then only the entries up to it sorted by
    # (distance, node) -- a stable full sort's first k, ties included, without its O(n^2 log n)
    kth = np.partition(d, k - 1, axis=1)[:, k - 1]
    rows, cols = np.nonzero(d <= kth[:, None])
    order = np.lexsort((cols, d[rows, cols], rows))
    rows, cols = rows[order], cols[order]
    rank = np.arange(len(rows)) - np.searchsorted(rows, rows, side="left")
    out = np.empty((n + 1, k), dtype=np.int64)
    first = rank < k
    out[rows[first], rank[first]] = cols[first] + 1
    return out


# -- deltas: new lengths of the touched routes ---------------------------------------------------
@nb.njit(cache=True, inline="always")
def delta_two_opt(R, L, dist, r, i, j):
    """New length of route ``r`` after reversing positions ``i..j`` (1 <= i < j <= cnt[r])."""
    a, b, c, d = R[r, i - 1], R[r, i], R[r, j], R[r, j + 1]
    return L[r] + dist[a, c] + dist[b, d] - dist[a, b] - dist[c, d]


@nb.njit(cache=True, inline="always")
def delta_or_opt(R, L, dist, r, i, k, j, rev):
    """New length of route ``r`` after moving segment ``i..i+k-1`` between positions ``j`` and ``j+1``.

    ``j`` is an edge ``(R[r, j], R[r, j+1])`` not touching the segment (``j <= i-2`` or
    ``j >= i+k``); ``rev`` inserts the segment reversed.
    """
    s0, s1 = R[r, i], R[r, i + k - 1]
    a, b = R[r, i - 1], R[r, i + k]
    u, v = R[r, j], R[r, j + 1]
    if rev:
        s0, s1 = s1, s0
    removed = dist[a, b] - dist[a, R[r, i]] - dist[R[r, i + k - 1], b]
    return L[r] + removed + dist[u, s0] + dist[s1, v] - dist[u, v]


@nb.njit(cache=True, inline="always")
def delta_relocate(R, L, dist, r1, i, r2, j):
    """New lengths ``(L1, L2)`` after moving node ``R[r1, i]`` between ``R[r2, j]`` and ``R[r2, j+1]``."""
    v = R[r1, i]
    a, b = R[r1, i - 1], R[r1, i + 1]
    c, d = R[r2, j], R[r2, j + 1]
    l1 = L[r1] + dist[a, b] - dist[a, v] - dist[v, b]
    l2 = L[r2] + dist[c, v] + dist[v, d] - dist[c, d]
    return l1, l2


@nb.njit(cache=True, inline="always")
def delta_swap(R, L, dist, r1, i, r2, j):
    """New lengths ``(L1, L2)`` after exchanging ``R[r1, i]`` and ``R[r2, j]`` (r1 != r2)."""
    u, v = R[r1, i], R[r2, j]
    a, b = R[r1, i - 1], R[r1, i + 1]
    c, d = R[r2, j - 1], R[r2, j + 1]
    l1 = L[r1] + dist[a, v] + dist[v, b] - dist[a, u] - dist[u, b]
    l2 = L[r2] + dist[c, u] + dist[u, d] - dist[c, v] - dist[v, d]
    return l1, l2


@nb.njit(cache=True, inline="always")
def delta_two_opt_star(R, L, P, dist, r1, i, r2, j):
    """New lengths after the tail exchange ``r1 = R1[..i] + R2[j+1..]``, ``r2 = R2[..j] + R1[i+1..]``."""
    l1 = P[r1, i] + dist[R[r1, i], R[r2, j + 1]] + (L[r2] - P[r2, j + 1])
    l2 = P[r2, j] + dist[R[r2, j], R[r1, i + 1]] + (L[r1] - P[r1, i + 1])
    return l1, l2


# -- moves (S is the state tuple) ---------------------------------------------------------------
@nb.njit(cache=True)
def apply_two_opt(S, dist, r, i, j):
    R = S[0]
    R[r, i : j + 1] = R[r, i : j + 1][::-1].copy()
    recompute(S, dist, r)


@nb.njit(cache=True)
def apply_or_opt(S, dist, r, i, k, j, rev):
    R, cnt = S[0], S[1]
    m = cnt[r]
    seg = R[r, i : i + k].copy()
    if rev:
        seg = seg[::-1].copy()
    out = np.empty(m + 2, dtype=np.int64)
    pos = 0
    if j < i:
        for t in range(0, j + 1):
            out[pos] = R[r, t]
            pos += 1
        for t in range(k):
            out[pos] = seg[t]
            pos += 1
        for t in range(j + 1, i):
            out[pos] = R[r, t]
            pos += 1
        for t in range(i + k, m + 2):
            out[pos] = R[r, t]
            pos += 1
    else:
        for t in range(0, i):
            out[pos] = R[r, t]
            pos += 1
        for t in range(i + k, j + 1):
            out[pos] = R[r, t]
            pos += 1
        for t in range(k):
            out[pos] = seg[t]
            pos += 1
        for t in range(j + 1, m + 2):
            out[pos] = R[r, t]
            pos += 1
    R[r, : m + 2] = out
    recompute(S, dist, r)


@nb.njit(cache=True)
def apply_relocate(S, dist, r1, i, r2, j):
    R, cnt = S[0], S[1]
    v = R[r1, i]
    m1, m2 = cnt[r1], cnt[r2]
    R[r1, i : m1 + 1] = R[r1, i + 1 : m1 + 2].copy()
    R[r2, j + 2 : m2 + 3] = R[r2, j + 1 : m2 + 2].copy()
    R[r2, j + 1] = v
    cnt[r1] = m1 - 1
    cnt[r2] = m2 + 1
    recompute(S, dist, r1)
    recompute(S, dist, r2)


@nb.njit(cache=True)
def apply_swap(S, dist, r1, i, r2, j):
    R = S[0]
    u = R[r1, i]
    R[r1, i] = R[r2, j]
    R[r2, j] = u
    recompute(S, dist, r1)
    recompute(S, dist, r2)


@nb.njit(cache=True)
def apply_two_opt_star(S, dist, r1, i, r2, j):
    R, cnt = S[0], S[1]
    m1, m2 = cnt[r1], cnt[r2]
    tail1 = R[r1, i + 1 : m1 + 2].copy()  # ends with the depot
    tail2 = R[r2, j + 1 : m2 + 2].copy()
    R[r1, i + 1 : i + 1 + tail2.size] = tail2
    R[r2, j + 1 : j + 1 + tail1.size] = tail1
    cnt[r1] = i + tail2.size - 1
    cnt[r2] = j + tail1.size - 1
    recompute(S, dist, r1)
    recompute(S, dist, r2)


# -- scalarisation and acceptance ---------------------------------------------------------------
@nb.njit(cache=True, inline="always")
def _g(f1, f2, w, z, s, kind):
    # ``s`` is folded into the weights by ``local_search`` (w / s): no division in the hot loop
    a = w[0] * (f1 - z[0])
    b = w[1] * (f2 - z[1])
    if kind == TCHEBYCHEFF:
        return max(abs(a), abs(b))
    return a + b


@nb.njit(cache=True, inline="always")
def _better(f1n, f2n, f, gcur, w, z, s, kind):
    gn = _g(f1n, f2n, w, z, s, kind)
    tol = max(_TOL, _REL * abs(gcur))
    if gn < gcur - tol:
        return True
    t1, t2 = max(_TOL, _REL * abs(f[0])), max(_TOL, _REL * abs(f[1]))
    if gn <= gcur + tol and f1n <= f[0] + t1 and f2n <= f[1] + t2:
        return f1n < f[0] - t1 or f2n < f[1] - t2
    return False


@nb.njit(cache=True, inline="always")
def _update_f(L, f):
    # f = (f1, f2, base total, base longest): the failed robots' part is in f[2], f[3]
    total = f[2]
    longest = f[3]
    for r in range(L.size):
        total += L[r]
        if L[r] > longest:
            longest = L[r]
    f[0] = total
    f[1] = longest


# -- neighbourhood scans: granular (Toth and Vigo 2003), node by node ----------------------------
# Candidate moves make a node ``v`` adjacent to one of its nearest neighbours ``nbr[v]``;
# relocations of ``v`` to the ends of every route (next to its start and the depot) and into one idle agent (per start) are
# always tried. The driver keeps a queue of "dirty" nodes (don't-look bits, Bentley 1992): a node
# leaves it when no move around it improves, and re-enters when a move changes its adjacency.


@nb.njit(cache=True, inline="always")
def _top3(L):
    """Indices of the three longest routes (-1 where fewer routes exist)."""
    i1 = i2 = i3 = -1
    for r in range(L.size):
        if i1 < 0 or L[r] > L[i1]:
            i1, i2, i3 = r, i1, i2
        elif i2 < 0 or L[r] > L[i2]:
            i2, i3 = r, i2
        elif i3 < 0 or L[r] > L[i3]:
            i3 = r
    return (i1, i2, i3)


@nb.njit(cache=True, inline="always")
def _om(L, top, r1, r2, floor):
    """Longest length among routes other than ``r1`` and ``r2``, and ``floor`` (the failed robots')."""
    for t in top:
        if t >= 0 and t != r1 and t != r2:
            return max(L[t], floor)
    return floor


# A found move is written to ``mv`` = (operator, r1, i, r2, j, k, rev) and applied by ``_apply``
# outside the candidate loops (a call inside them costs more than the evaluations themselves).
TWO_OPT, OR_OPT, RELOCATE, SWAP, TWO_OPT_STAR = 0, 1, 2, 3, 4


@nb.njit(cache=True, inline="always")
def _found(mv, op, r1, i, r2, j, k, rev):
    mv[0], mv[1], mv[2], mv[3], mv[4], mv[5], mv[6] = op, r1, i, r2, j, k, rev
    return True


@nb.njit(cache=True, inline="always")
def _node_two_opt(S, dist, nbr, f, w, z, s, kind, gcur, top, v, mv):
    R, cnt, L, P, pr, pi = S
    r = pr[v]
    iv = pi[v]
    om = _om(L, top, r, r, f[3])
    for u in nbr[v]:
        if pr[u] != r:
            continue
        iu = pi[u]
        if iu > iv + 1:  # reverse iv..iu-1: new edge (v, u)
            i, j = iv, iu - 1
        elif iu < iv - 1:  # reverse iu+1..iv: new edge (u, v)
            i, j = iu + 1, iv
        else:
            continue
        ln = delta_two_opt(R, L, dist, r, i, j)
        if _better(f[0] + ln - L[r], max(ln, om), f, gcur, w, z, s, kind):
            return _found(mv, TWO_OPT, r, i, r, j, 0, 0)
    return False


@nb.njit(cache=True, inline="always")
def _node_or_opt(S, dist, nbr, f, w, z, s, kind, gcur, top, v, mv):
    R, cnt, L, P, pr, pi = S
    r = pr[v]
    i = pi[v]
    m = cnt[r]
    om = _om(L, top, r, r, f[3])
    for k in range(1, 4):
        if i + k - 1 > m or m - k < 1:
            break
        for end in range(2 if k > 1 else 1):
            sv = R[r, i] if end == 0 else R[r, i + k - 1]
            for u in nbr[sv]:
                if pr[u] != r:
                    continue
                iu = pi[u]
                if i <= iu <= i + k - 1:
                    continue
                for c in range(2):
                    # sv next to u: after u (j = iu) or before u (j = iu - 1), orientation to match
                    j = iu if c == 0 else iu - 1
                    if i - 1 <= j <= i + k - 1:
                        continue
                    rev = (c == 0) == (end == 1)
                    ln = delta_or_opt(R, L, dist, r, i, k, j, rev)
                    if _better(f[0] + ln - L[r], max(ln, om), f, gcur, w, z, s, kind):
                        return _found(mv, OR_OPT, r, i, r, j, k, 1 if rev else 0)
    return False


@nb.njit(cache=True, inline="always")
def _pair_better(L, f, w, z, s, kind, gcur, top, r1, r2, l1, l2):
    """Is a move that gives routes ``r1, r2`` the lengths ``l1, l2`` an improvement?"""
    f1n = f[0] + l1 - L[r1] + l2 - L[r2]
    f2n = max(max(l1, l2), _om(L, top, r1, r2, f[3]))
    return _better(f1n, f2n, f, gcur, w, z, s, kind)


@nb.njit(cache=True, inline="always")
def _relocate_ok(R, L, dist, f, w, z, s, kind, gcur, top, r1, i, r2, j):
    l1, l2 = delta_relocate(R, L, dist, r1, i, r2, j)
    return _pair_better(L, f, w, z, s, kind, gcur, top, r1, r2, l1, l2)


@nb.njit(cache=True, inline="always")
def _node_relocate(S, dist, nbr, f, w, z, s, kind, gcur, top, v, mv):
    R, cnt, L, P, pr, pi = S
    a = L.size
    r1 = pr[v]
    i = pi[v]
    for u in nbr[v]:
        r2 = pr[u]
        if r2 == r1:
            continue
        for j in (pi[u], pi[u] - 1):
            if _relocate_ok(R, L, dist, f, w, z, s, kind, gcur, top, r1, i, r2, j):
                return _found(mv, RELOCATE, r1, i, r2, j, 0, 0)
    seen_empty = -1
    for r2 in range(a):
        if r2 == r1:
            continue
        if cnt[r2] == 0:
            if seen_empty >= 0 and R[r2, 0] == R[seen_empty, 0] and P[r2, 0] == P[seen_empty, 0]:
                continue  # idle agents with the same start and offset are alike: try one
            seen_empty = r2
        for j in (0, cnt[r2]):
            if _relocate_ok(R, L, dist, f, w, z, s, kind, gcur, top, r1, i, r2, j):
                return _found(mv, RELOCATE, r1, i, r2, j, 0, 0)
    return False


@nb.njit(cache=True, inline="always")
def _node_swap(S, dist, nbr, f, w, z, s, kind, gcur, top, v, mv):
    R, cnt, L, P, pr, pi = S
    r1 = pr[v]
    i = pi[v]
    for u in nbr[v]:
        r2 = pr[u]
        if r2 == r1:
            continue
        for j in (pi[u] - 1, pi[u], pi[u] + 1):  # v beside u, or in u's place
            if j < 1 or j > cnt[r2]:
                continue
            l1, l2 = delta_swap(R, L, dist, r1, i, r2, j)
            if _pair_better(L, f, w, z, s, kind, gcur, top, r1, r2, l1, l2):
                return _found(mv, SWAP, r1, i, r2, j, 0, 0)
    return False


@nb.njit(cache=True, inline="always")
def _node_two_opt_star(S, dist, nbr, f, w, z, s, kind, gcur, top, v, mv):
    R, cnt, L, P, pr, pi = S
    r1 = pr[v]
    iv = pi[v]
    for u in nbr[v]:
        r2 = pr[u]
        if r2 == r1:
            continue
        iu = pi[u]
        for c in range(2):
            # c = 0: r1 = R1[..v] + R2[u..]; c = 1: r2 = R2[..u] + R1[v..]
            i, j = (iv, iu - 1) if c == 0 else (iv - 1, iu)
            l1, l2 = delta_two_opt_star(R, L, P, dist, r1, i, r2, j)
            if _pair_better(L, f, w, z, s, kind, gcur, top, r1, r2, l1, l2):
                return _found(mv, TWO_OPT_STAR, r1, i, r2, j, 0, 0)
    return False


@nb.njit(cache=True)
def _apply(S, dist, mv, touched):
    """Apply move ``mv``; list in ``touched`` (count first) the nodes whose neighbours change."""
    R = S[0]
    op, r1, i, r2, j, k, rev = mv[0], mv[1], mv[2], mv[3], mv[4], mv[5], mv[6]
    if op == TWO_OPT:
        nodes = (R[r1, i - 1], R[r1, i], R[r1, j], R[r1, j + 1], 0, 0)
        apply_two_opt(S, dist, r1, i, j)
    elif op == OR_OPT:
        nodes = (R[r1, i - 1], R[r1, i], R[r1, i + k - 1], R[r1, i + k], R[r1, j], R[r1, j + 1])
        apply_or_opt(S, dist, r1, i, k, j, rev == 1)
    elif op == RELOCATE:
        nodes = (R[r1, i - 1], R[r1, i], R[r1, i + 1], R[r2, j], R[r2, j + 1], 0)
        apply_relocate(S, dist, r1, i, r2, j)
    elif op == SWAP:
        nodes = (R[r1, i - 1], R[r1, i + 1], R[r2, j - 1], R[r2, j + 1], R[r1, i], R[r2, j])
        apply_swap(S, dist, r1, i, r2, j)
    else:
        nodes = (R[r1, i], R[r1, i + 1], R[r2, j], R[r2, j + 1], 0, 0)
        apply_two_opt_star(S, dist, r1, i, r2, j)
    touched[0] = 0
    n_rows = S[4].size  # nodes 0..n: a route's start row (a robot's own, > n) is no node
    for v in nodes:
        if 0 < v < n_rows:
            touched[0] += 1
            touched[touched[0]] = v


@nb.njit(cache=True, inline="always")
def _push(queue, dirty, head, size, v):
    if not dirty[v]:
        dirty[v] = True
        queue[(head + size) % queue.size] = v
        size += 1
    return size


@nb.njit(cache=True)
def _search(S, dist, nbr, w, z, s, kind, max_steps, base):
    R, cnt, L, P, pr, pi = S
    n = pr.size - 1
    f = np.zeros(4)
    f[2], f[3] = base[0], base[1]
    _update_f(L, f)
    queue = np.random.permutation(n) + 1  # circular FIFO of dirty nodes
    head, size = 0, n
    dirty = np.ones(n + 1, dtype=np.bool_)
    touched = np.zeros(7, dtype=np.int64)
    mv = np.zeros(7, dtype=np.int64)
    order = np.arange(5)
    steps = 0
    while steps < max_steps and size > 0:
        v = queue[head]
        head = (head + 1) % n
        size -= 1
        dirty[v] = False
        gcur = _g(f[0], f[1], w, z, s, kind)
        top = _top3(L)
        np.random.shuffle(order)
        improved = False
        for op in order:
            if op == TWO_OPT:
                improved = _node_two_opt(S, dist, nbr, f, w, z, s, kind, gcur, top, v, mv)
            elif op == OR_OPT:
                improved = _node_or_opt(S, dist, nbr, f, w, z, s, kind, gcur, top, v, mv)
            elif op == RELOCATE:
                improved = _node_relocate(S, dist, nbr, f, w, z, s, kind, gcur, top, v, mv)
            elif op == SWAP:
                improved = _node_swap(S, dist, nbr, f, w, z, s, kind, gcur, top, v, mv)
            else:
                improved = _node_two_opt_star(S, dist, nbr, f, w, z, s, kind, gcur, top, v, mv)
            if improved:
                break
        if not improved:
            continue
        _apply(S, dist, mv, touched)
        steps += 1
        old_f2 = f[1]
        _update_f(L, f)
        for t in range(1, touched[0] + 1):
            size = _push(queue, dirty, head, size, touched[t])
        new_longest = _top3(L)[0]
        if f[1] != old_f2 or new_longest != top[0]:
            # the makespan moved: moves around the (new) longest route may now pay off
            for t in range(1, cnt[new_longest] + 1):
                size = _push(queue, dirty, head, size, R[new_longest, t])
    return steps


@nb.njit(cache=True)
def local_search(x, dist, nbr, n, a, w, z, s, kind, max_steps, seed, starts, offsets, base):
    """Improve permutation ``x`` for weights ``w: (2,)``; returns ``(new x, improving moves made)``.

    ``nbr``: neighbour lists (:func:`neighbor_lists`); ``z``/``s``: (2,) ideal point and scale of
    the objectives; ``kind``: WEIGHTED_SUM or TCHEBYCHEFF; ``seed`` fixes the random scan order;
    ``starts, offsets, base``: where the routes start (module doc; zeros for a fresh plan).
    """
    np.random.seed(seed)
    S = routes_state(x, dist, n, a, starts, offsets)
    ws = w / s
    steps = _search(S, dist, nbr, ws, z, s, kind, max_steps, base)
    out = np.empty_like(x)
    encode_into(S[0], S[1], n, out)
    return out, steps


@nb.njit(cache=True)
def local_search_population(X, dist, nbr, n, a, W, z, s, kind, max_steps, seeds, starts, offsets, base):
    """:func:`local_search` on every row of ``X: (m, n+A-1)`` with weights ``W: (m, 2)``."""
    out = np.empty_like(X)
    for row in range(X.shape[0]):
        out[row], _ = local_search(
            X[row], dist, nbr, n, a, W[row], z, s, kind, max_steps, seeds[row], starts, offsets, base
        )
    return out


def fresh_origin(n_agents: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(starts, offsets, base)`` of a fresh plan: every route from the depot, nothing travelled."""
    return np.zeros(n_agents, dtype=np.int64), np.zeros(n_agents), np.zeros(2)


def residual_origin(residual) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(starts, offsets, base)`` of a :class:`momtsp_env.Residual` (a re-plan)."""
    return (
        np.ascontiguousarray(residual.starts, dtype=np.int64),
        np.ascontiguousarray(residual.offsets, dtype=np.float64),
        np.ascontiguousarray(residual.base, dtype=np.float64),
    )


def search_rows(
    X: np.ndarray,
    dist: np.ndarray,
    nbr: np.ndarray,
    n: int,
    n_agents: int,
    W: np.ndarray,
    ideal: np.ndarray,
    scale: np.ndarray,
    kind: int,
    max_steps: int,
    seeds: np.ndarray,
    origin,
) -> np.ndarray:
    """:func:`local_search_population` on every row of ``X: (m, n+A-1)``, its arguments brought to the one
    dtype and layout the kernel is compiled for (every caller comes through here: another layout, a
    read-only ``W`` say, would compile a second numba signature, about 40 s); ``W: (m, 2)`` or ``(2,)``
    (broadcast); ``origin``: ``(starts, offsets, base)``."""
    return local_search_population(
        kernel_array(X, np.int64),
        kernel_array(dist, np.float64),
        kernel_array(nbr, np.int64),
        int(n),
        int(n_agents),
        np.array(np.broadcast_to(W, (len(X), 2)), dtype=np.float64),  # a writable copy
        kernel_array(ideal, np.float64),
        kernel_array(scale, np.float64),
        int(kind),
        int(max_steps),
        kernel_array(seeds, np.int64),
        *(kernel_array(a, a.dtype) for a in origin),
    )


def kernel_array(a, dtype) -> np.ndarray:
    """``a`` as the kernel takes it: C-contiguous ``dtype``, writable (a read-only array, a torch tensor's
    buffer say, is another numba type: copied)."""
    out = np.ascontiguousarray(a, dtype=dtype)
    return out if out.flags.writeable else out.copy()


def improve(
    X: np.ndarray,
    dist: np.ndarray | None,
    weights: np.ndarray,
    *,
    seeds: np.ndarray,
    scalarization: str = "tchebycheff",
    ideal: np.ndarray | None = None,
    scale: np.ndarray | None = None,
    max_steps: int = 30,
    neighbors: int | np.ndarray = 10,
    residual=None,
) -> np.ndarray:
    """The local search on every row of ``X: (m, n+A-1)`` (delimiter encodings), keyword form.

    ``dist: (n+1, n+1)`` of a fresh plan, or ``residual`` (a :class:`momtsp_env.Residual`: its matrix,
    starts and offsets; ``dist`` is then ignored and may be None); ``weights: (m, 2)`` per row;
    ``scalarization`` "tchebycheff" or "weighted_sum" of ``(f - ideal) / scale`` (default ideal 0,
    scale 1); at most ``max_steps`` improving moves per row; ``neighbors``: the number of nearest neighbours
    per node (granular moves), or their table ``(n+1, k)`` from :func:`neighbor_lists` (O(n^2) to make, 11 ms at
    n = 1,000: a caller searching one instance many times makes it once); ``seeds: (m,)`` fix the scan orders.
    Returns the improved encodings ``(m, n+A-1)``.
    """
    if scalarization not in SCALARIZATIONS:
        raise ValueError(f"scalarization must be one of {list(SCALARIZATIONS)}, got {scalarization!r}")
    X = np.ascontiguousarray(X, dtype=np.int64)
    if residual is None:
        dist = np.ascontiguousarray(dist, dtype=np.float64)
        n = dist.shape[0] - 1
        n_agents = X.shape[1] - n + 1
        origin = fresh_origin(n_agents)
    else:
        dist, n, n_agents = np.ascontiguousarray(residual.dist), residual.n, residual.n_agents
        origin = residual_origin(residual)
    z = np.zeros(2) if ideal is None else ideal
    s = np.ones(2) if scale is None else scale
    if isinstance(neighbors, np.ndarray):
        if neighbors.ndim != 2 or neighbors.shape[0] != n + 1:
            raise ValueError(
                f"neighbors must be a (n+1, k) = ({n + 1}, k) table from neighbor_lists, got shape {neighbors.shape}"
            )
        nbr = neighbors
    else:
        nbr = neighbor_lists(dist[: n + 1, : n + 1], neighbors)
    return search_rows(
        X, dist, nbr, n, n_agents, weights, z, s, SCALARIZATIONS[scalarization], max_steps, seeds, origin
    )
