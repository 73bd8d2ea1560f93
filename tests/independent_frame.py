"""An independent dense frame solver for cross-checking femnet's problem engine.

Written from the textbook, sharing no code with femnet's frame layer: every
(fibre, node) incidence gets its own (ux, uy, theta); the classic 6x6 frame
element (EA/l, 12EI/l^3, ...) rotated by T^T k T; crosslinks, supports,
periodic images and the zero-mean condition are linear constraints C u = g
enforced with Lagrange multipliers in one dense KKT solve.
"""

import numpy as np


def frame_element(l, EA, EI):
    k = np.zeros((6, 6))
    k[np.ix_([0, 3], [0, 3])] = EA / l * np.array([[1, -1], [-1, 1]])
    b = EI / l ** 3 * np.array([[12, 6 * l, -12, 6 * l], [6 * l, 4 * l * l, -6 * l, 2 * l * l],
                                [-12, -6 * l, 12, -6 * l], [6 * l, 2 * l * l, -6 * l, 4 * l * l]])
    k[np.ix_([1, 2, 4, 5], [1, 2, 4, 5])] = b
    return k


def solve_dense(p):
    """Returns ``(u (n, 2), axial (m,), reaction (n, 2))`` of a femnet Problem."""
    n, m = p.n_nodes, p.n_segments
    inc = {}
    for s in range(m):
        for node in p.segments[s]:
            inc.setdefault((int(p.filament[s]), int(node)), len(inc))
    N = 3 * len(inc)
    K, f = np.zeros((N, N)), np.zeros(N)
    box = None if p.box is None else np.asarray(p.box)
    E = np.zeros((2, 2)) if p.strain is None else np.asarray(p.strain)
    ks, Ts, d0s, idxs = [], [], [], []
    for s in range(m):
        a, b = p.segments[s]
        fib = int(p.filament[s])
        v = p.points[b] - p.points[a]
        img = np.zeros(2)
        if box is not None:
            img = p.shift[s] * box
            v = v + img
        l = np.hypot(*v)
        c, si = v / l
        R = np.array([[c, si, 0], [-si, c, 0], [0, 0, 1]])
        T = np.zeros((6, 6))
        T[:3, :3] = T[3:, 3:] = R
        k = T.T @ frame_element(l, p.fibre_mu[fib], p.fibre_kappa[fib]) @ T
        idx = np.r_[3 * inc[(fib, int(a))]:3 * inc[(fib, int(a))] + 3, 3 * inc[(fib, int(b))]:3 * inc[(fib, int(b))] + 3]
        K[np.ix_(idx, idx)] += k
        d0 = np.zeros(6)
        d0[3:5] = E @ img                          # the image moves by E (shift * box)
        f[idx] -= k @ d0
        ks.append(k); Ts.append(T); d0s.append(d0); idxs.append(idx)
    rows, g = [], []

    def con(coefs, value=0.0):
        r = np.zeros(N)
        for i, cval in coefs:
            r[i] += cval
        rows.append(r); g.append(value)
    by_node = {}
    for (fib, node), i in inc.items():
        by_node.setdefault(node, []).append((fib, i))
    periodic_free = box is not None and not p.fix[:, :2].any()
    force = p.force.copy()
    if periodic_free:
        force = force - force.sum(0) / n
    for node, lst in by_node.items():
        i0 = lst[0][1]
        for _, i in lst[1:]:
            con([(3 * i0, 1), (3 * i, -1)]); con([(3 * i0 + 1, 1), (3 * i + 1, -1)])
            if p.joint[node] == 1 and not p.fix[node, 2]:
                con([(3 * i0 + 2, 1), (3 * i + 2, -1)])
        if p.joint[node] == 2 and len(lst) > 1:
            for x in range(len(lst)):
                for y in range(x + 1, len(lst)):
                    ii, jj = 3 * lst[x][1] + 2, 3 * lst[y][1] + 2
                    kt = p.k_theta[node]
                    K[ii, ii] += kt; K[jj, jj] += kt; K[ii, jj] -= kt; K[jj, ii] -= kt
        for ax in (0, 1):
            if p.fix[node, ax]:
                con([(3 * i0 + ax, 1)], p.prescribed[node, ax])
        if p.fix[node, 2]:
            for _, i in lst:
                con([(3 * i + 2, 1)])
        f[3 * i0:3 * i0 + 2] += force[node]
    for node, fib, mval in zip(p.moment_node, p.moment_fibre, p.moment_value):
        f[3 * inc[(int(fib), int(node))] + 2] += mval
    if periodic_free:
        for ax in (0, 1):
            con([(3 * lst[0][1] + ax, 1.0 / n) for lst in by_node.values()])
    C = np.array(rows)
    A = np.block([[K, C.T], [C, np.zeros((len(C), len(C)))]])
    rhs = np.r_[f, g]
    # symmetric scaling and iterative refinement (residuals in extended
    # precision): random networks have stiffness contrasts of 1e12 and more
    dg = np.abs(np.diag(A))
    D = 1.0 / np.sqrt(np.where(dg > 0, dg, 1.0))
    lu = __import__("scipy.linalg", fromlist=["lu_factor"])
    F = lu.lu_factor(D[:, None] * A * D[None, :])
    sol = D * lu.lu_solve(F, D * rhs)
    Al = A.astype(np.longdouble)
    for _ in range(4):
        r = np.asarray(rhs.astype(np.longdouble) - Al @ sol.astype(np.longdouble), float)
        sol = sol + D * lu.lu_solve(F, D * r)
    x = sol[:N]
    u = np.array([x[3 * by_node[i][0][1]:3 * by_node[i][0][1] + 2] for i in range(n)])
    axial = np.array([(Ts[s] @ (ks[s] @ (x[idxs[s]] + d0s[s])))[3] for s in range(m)])
    reaction = np.zeros((n, 2))
    fint = np.zeros(N)
    for s in range(m):
        fint[idxs[s]] += ks[s] @ (x[idxs[s]] + d0s[s])
    for node, lst in by_node.items():
        tot = sum(fint[3 * i:3 * i + 2] for _, i in lst)
        reaction[node] = np.where(p.fix[node, :2], tot - force[node], 0.0)
    return u, axial, reaction
