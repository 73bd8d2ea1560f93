"""Post-processing of a frame solution: energies, translations, midpoints.

Only computed when an output asks for them.  Pass the :class:`ElementSystem`
already built for the solve (``system=``) so nothing is recomputed.
"""

import numpy as np

from femnet.frame.assembly import element_system
from femnet.frame.elements import TERMS, local_frames, midpoint_local

#: elements per chunk of :func:`column_energies`: temporaries (chunk, 2 w, k)
CHUNK = 1024


def imposed_arrays(imposed, width=6):
    """``(idx (k,), d0 (k, 2 w))`` from a load's ``imposed``: a dict element ->
    (2 w,) (a few elements, e.g. the dipole) or already a pair of arrays (every
    element, e.g. prescribed displacements or a macroscopic strain); ``w`` the
    dofs per segment end (3 in 2D, 6 in 3D), ``width`` = 2 w the columns of
    an empty ``d0``."""
    if imposed is None or len(imposed) == 0:
        return np.zeros(0, np.int64), np.zeros((0, width))
    if isinstance(imposed, dict):
        return np.fromiter(imposed.keys(), int), np.array(list(imposed.values()))
    idx, d0 = imposed
    return np.asarray(idx, np.int64), np.asarray(d0, float)


def element_displacements(dofs_elem, x, imposed=None):
    """(e, 2 w) element end values (``w`` = 3 in 2D, 6 in 3D) from the global
    solution ``x`` and the element dofs ``dofs_elem`` (e, 2 w); fixed dofs are 0.

    ``imposed`` (see :func:`imposed_arrays`) is added: a dipole segment sees
    its origin end at the shifted image, a supported node its prescribed
    displacement, a periodic image its affine displacement.
    """
    d = np.where(dofs_elem >= 0, x[np.maximum(dofs_elem, 0)], 0.0)
    idx, d0 = imposed_arrays(imposed, dofs_elem.shape[1])
    if len(idx):
        np.add.at(d, idx, d0)
    return d


def _element_values(net, dofs, x, load, system):
    system = system if system is not None else element_system(net, dofs)
    return system, element_displacements(system.edofs, x, load.imposed if load is not None else None)


def segment_energies(net, dofs, x, load=None, system=None):
    """Per-segment ``(stretch (m,), bend (m,), twist (m,) or None)`` energies.

    ``1/2 k_r (F_r . d)^2`` summed over the stretching, bending and (3D)
    twist terms of :func:`~femnet.frame.elements.element_factors`
    (:data:`~femnet.frame.elements.TERMS`), i.e. ``mu/(2l) (u_b - u_a)^2``,
    ``kappa/(2 l^3) (S w)^T K_ref (S w)`` per bending plane and
    ``kappa_t/(2l) (phi_b - phi_a)^2``; ``twist`` is None in 2D.  With
    explicit midpoints the two halves of a segment are summed.
    """
    system, d = _element_values(net, dofs, x, load, system)
    return view_energies(system, d, net.n_segments, dofs.n_springs)


def view_energies(system, d, m, n_springs=0):
    """Per-segment ``(stretch (m,), bend (m,), twist (m,) or None)`` from element
    views ``d`` (e, 2 w); ``twist`` is None in 2D.

    The springs (the last ``n_springs`` elements) are left out; explicit
    midpoint halves (``2 m`` segment elements) are summed.
    """
    nb = len(d) - n_springs
    e = term_energies(system.F[:nb], system.k[:nb], d[:nb])
    out = [e["stretch"], e["bend"], e["twist"] if system.t.shape[1] == 3 else None]
    if nb != m:
        out = [None if a is None else a[:m] + a[m:] for a in out]
    return tuple(out)


def column_energies(system, X, imposed=None, m=None, n_springs=0):
    """Per-segment energies of every column of ``X`` (n_dof, k): a dict of
    ``stretch``, ``bend`` and ``twist`` (m, k) (twist 0 in 2D).

    ``1/2 k_r (F_r . d)^2`` (:func:`term_energies`) with the element views
    ``d`` of ``X``; ``imposed`` ``(elems, cols, d0)`` adds the end
    displacements ``d0`` (p, 2 w) to element ``elems`` in column ``cols``.
    The springs (the last ``n_springs`` elements) are left out; explicit
    midpoint halves (``2 m`` segment elements) are summed.  Computed in
    element chunks (:data:`CHUNK`), so no (e, 2 w, k) array of views is ever
    held.
    """
    X = np.asarray(X, dtype=float).reshape(system.n_dof, -1)
    nb, k = len(system.edofs) - n_springs, X.shape[1]
    Xc = np.ascontiguousarray(X)                          # C order: whole rows gathered
    out = {kind: np.empty((nb, k)) for kind in ("stretch", "bend", "twist")}
    if imposed is not None and len(imposed[0]):
        order = np.argsort(imposed[0], kind="stable")
        elems, cols, d0 = (np.asarray(a)[order] for a in imposed)
    else:
        elems = cols = d0 = None
    for a in range(0, nb, CHUNK):
        sl = slice(a, min(a + CHUNK, nb))
        e = system.edofs[sl]
        D = np.take(Xc, np.maximum(e, 0), axis=0)                        # (c, 2 w, k)
        D[e < 0] = 0.0
        if elems is not None:
            lo, hi = np.searchsorted(elems, [sl.start, sl.stop])
            if hi > lo:
                np.add.at(D, (elems[lo:hi] - a, slice(None), cols[lo:hi]), d0[lo:hi])
        for kind, e in term_energies(system.F[sl], system.k[sl], D).items():
            out[kind][sl] = e
    if m is not None and nb != m:
        out = {kind: e[:m] + e[m:] for kind, e in out.items()}
    return out


def term_energies(F, k, d):
    """Energies ``1/2 k_r (F_r . d)^2`` of element views ``d`` (e, 2 w) or
    (e, 2 w, c) for the rank-one factors ``F`` (e, R, 2 w), ``k`` (e, R),
    summed per kind of :data:`~femnet.frame.elements.TERMS`: a dict
    ``stretch``, ``bend``, ``twist`` of (e,) or (e, c) (2D: ``R = 3``,
    ``w = 3``, twist 0; 3D: ``R = 6``, ``w = 6``)."""
    p = np.matmul(F, d if d.ndim == 3 else d[:, :, None])                  # (e, R, c)
    p *= p
    p *= 0.5 * k[:, :, None]
    if d.ndim == 2:
        p = p[:, :, 0]
    dim = 2 if F.shape[2] == 6 else 3
    return {kind: p[:, sl].sum(axis=1) for kind, sl in TERMS[dim].items()}


def spring_energies(dofs, x):
    """(p,) energies ``1/2 k_theta |theta_i - theta_j|^2`` of the rotational
    springs, one per pair of fibres at a spring node (in 3D the sum of the
    pair's three scalar springs, :mod:`femnet.frame.dofs`); (p, k) for the
    columns of ``x`` (n_dof, k)."""
    cols = np.shape(x)[1:]
    if not dofs.n_springs:
        return np.zeros((0,) + cols)
    dth = x[dofs.springs[:, 0]] - x[dofs.springs[:, 1]]
    e = 0.5 * dofs.spring_k.reshape((-1,) + (1,) * len(cols)) * dth ** 2
    return e if dofs.dim == 2 else e.reshape((-1, dofs.n_rot_comp) + cols).sum(axis=1)


def nodal_displacement(net, dofs, x):
    """(n, dim) node translations (pinned nodes 0)."""
    t = dofs.trans
    return np.where(t >= 0, x[np.maximum(t, 0)], 0.0)


def midpoint_displacement(net, dofs, x, load=None, system=None, d=None):
    """(e, dim) exact midpoint translations of every element (the first m: the
    segments); ``d`` the element views (e, 2 w) of ``x`` where the caller
    has them (:func:`element_displacements`), gathered here if None.

    With explicit midpoint dofs they are read off; otherwise recovered from the
    Hermite interpolant (identical, see the condensation test), in 3D in both
    bending planes of the local frame ``(t, e1, e2)``
    (:func:`~femnet.frame.elements.local_frames`: deflection ``e1 . U`` with
    slope ``e2 . r``, deflection ``e2 . U`` with slope ``-e1 . r``).  For a
    dipole the segment's own view of its ends is used (imposed shift included).
    """
    dim, w = dofs.dim, dofs.end_width
    if dofs.mid is not None:
        return x[dofs.mid[:, :dim]]
    if d is None or system is None:
        system, d = _element_values(net, dofs, x, load, system)
    t = system.t
    ua, ub = d[:, :dim], d[:, w:w + dim]
    if dim == 2:
        planes = [(np.column_stack([-t[:, 1], t[:, 0]]), d[:, 2], d[:, 5])]
    else:
        e1, e2 = local_frames(t)[:, 1:].transpose(1, 0, 2)
        ra, rb = d[:, dim:w], d[:, w + dim:]
        planes = [(e1, (ra * e2).sum(1), (rb * e2).sum(1)),
                  (e2, -(ra * e1).sum(1), -(rb * e1).sum(1))]
    uta, utb = (ua * t).sum(1), (ub * t).sum(1)
    out = (0.5 * (uta + utb))[:, None] * t                  # linear stretch
    for nrm, sa, sb in planes:                              # cubic deflection per plane
        dl = np.column_stack([uta, (ua * nrm).sum(1), sa, utb, (ub * nrm).sum(1), sb])
        out = out + midpoint_local(dl, system.lengths)[:, 1:2] * nrm
    return out
