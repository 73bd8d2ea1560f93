"""Null modes of the frame: rigid-body modes (the near-null space for AMG)
and the free spin of straight fibres between ball joints (3D).

A free frame moves rigidly in ``dim + n_rot_comp`` ways.  2D: the two
translations (every node translation 1 in that direction, rotations 0) and
the in-plane rotation about the origin (translation dofs ``(-y, x)`` of
their node, every rotation dof 1).  3D: the three translations and the
three rotations ``omega = e_j`` about the origin (translation dofs
``omega x r``, rotation component j of every incidence 1).  Solvers take the
modes as an array, never a network.

In 3D a straight fibre whose rotations no other element touches (every node
of it a ball joint: hinged or a fibre node, none welded to another fibre,
clamped or on a spring) spins freely about its own axis: the rotation
vector ``t`` at every incidence of the fibre, translations 0, stores no
energy and carries no force.  :func:`remove_spins` fixes one rotation
component of each such fibre, which removes the mode exactly and leaves the
solution otherwise unchanged; curved fibres have no such mode, and real
mechanisms are left to the solvers' floppy checks.
"""

import numpy as np
import scipy.sparse as sp

from femnet.frame.dofs import DofMap

#: a fibre is straight when every segment vector is off its chord's direction
#: by at most this times the coordinate scale (the largest of ``|points|`` and
#: the chord length): rounding, not the angle of a short segment, decides
STRAIGHT_TOL = 1e-12


def rigid_body_modes(coords_trans, trans_dofs, rot_dofs, n_dof):
    """(n_dof, 3) (2D) or (n_dof, 6) (3D) rigid-body modes: the translations
    x, y (, z), then the rotations about the origin (2D: about z; 3D: about
    x, y, z).

    Parameters
    ----------
    coords_trans : (n, dim) positions of the nodes that carry translations
    trans_dofs : (n, dim) their translation dof numbers (-1: fixed, skipped)
    rot_dofs : (k, n_rot_comp) rotation dofs by component (node and midpoint
        rotations; -1 skipped); in 2D also (k,)
    n_dof : int
    """
    x = np.asarray(coords_trans, dtype=float)
    t = np.asarray(trans_dofs)
    r = np.asarray(rot_dofs)
    r = r.reshape(len(r), -1)
    dim = x.shape[1]
    axes = np.eye(3)[2:] if dim == 2 else np.eye(3)
    x3 = np.column_stack([x, np.zeros((len(x), 3 - dim))])
    ok = t >= 0
    B = np.zeros((n_dof, dim + len(axes)))
    for c in range(dim):
        B[t[ok[:, c], c], c] = 1.0
    for j, w in enumerate(axes):
        B[t[ok], dim + j] = np.cross(w, x3)[:, :dim][ok]
        B[r[r[:, j] >= 0, j], dim + j] = 1.0
    return B


def network_rigid_body_modes(net, dofs):
    """:func:`rigid_body_modes` of ``net`` numbered by ``dofs`` (fixed dofs left out)."""
    rot, _ = _incidence_rotations(dofs, np.zeros(len(dofs.elem), np.int64))
    return rigid_body_modes(net.points, dofs.trans, rot, dofs.n_dof)


def fibre_axes(model):
    """``(straight (nf,) bool, first (nf,), axis (nf, 3))``: which fibres are
    straight (:data:`STRAIGHT_TOL`), the first segment of every fibre (-1:
    none) and the unit direction of its chord (0 for a closed fibre)."""
    fil = np.asarray(model.filament)
    v = model.segment_vectors()
    nf = int(fil.max(initial=-1)) + 1
    chord = np.zeros((nf, 3))
    np.add.at(chord, fil, v)
    length = np.linalg.norm(chord, axis=1)
    axis = np.divide(chord, length[:, None], out=np.zeros_like(chord), where=length[:, None] > 0)
    scale = np.maximum(length, np.abs(np.asarray(model.points)).max(initial=0.0))
    off = np.linalg.norm(np.cross(v, axis[fil]), axis=1) > STRAIGHT_TOL * scale[fil]
    straight = length > 0
    straight[fil[off]] = False
    fibres, start = np.unique(fil, return_index=True)
    first = np.full(nf, -1)
    first[fibres] = start
    return straight & (first >= 0), first, axis


def _incidence_rotations(dofs, filament):
    """``(rot (r, n_rot_comp), owner (r,))``: the rotation dofs of every
    segment end (then every explicit midpoint) and the fibre they belong to."""
    rot = [dofs.elem[:, dofs.rotation_columns(end)] for end in (0, 1)]
    if dofs.mid is not None:
        rot.append(dofs.mid[:, dofs.dim:])
    return np.concatenate(rot), np.tile(filament, len(rot))


def spin_fibres(model, dofs):
    """Fibres of a 3D ``model`` that spin freely about their axis, and the dof
    that :func:`remove_spins` fixes for each.

    A fibre spins when it is straight (:data:`STRAIGHT_TOL`, open) and each of its
    rotation vectors is free (no clamp), belongs to it alone (not welded to
    another fibre) and is on no spring of nonzero ``k_theta``.  Returns ``(fibres (k,), dof (k,))``:
    ``dof`` the component of the rotation at the ``a`` end of the fibre's
    first segment along which its axis is largest (``|t_i|`` maximal), so
    that subtracting a multiple of the spin makes it zero.  2D: none.
    """
    if dofs.dim != 3 or not len(model.segments):
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    fil = np.asarray(model.filament)
    straight, first, axis = fibre_axes(model)
    bad = ~straight
    rot, owner = _incidence_rotations(dofs, fil)
    bad[owner[(rot < 0).any(axis=1)]] = True                       # clamped (or fixed)
    slot = rot[:, 0]
    if dofs.n_springs:                                             # on a (stiff) spring
        bad[owner[np.isin(slot, dofs.springs[dofs.spring_k != 0])]] = True
    pairs = np.unique(np.column_stack([slot, owner])[slot >= 0], axis=0)
    shared = np.bincount(pairs[:, 0], minlength=dofs.n_dof) > 1     # welded to another fibre
    bad[owner[(slot >= 0) & shared[np.maximum(slot, 0)]]] = True
    spin = np.nonzero(~bad)[0]
    seg = first[spin]
    dof = dofs.elem[seg, dofs.rotation_columns(0)[np.argmax(np.abs(axis[spin]), axis=1)]]
    return spin, dof


def spin_modes(model, dofs, fibres):
    """(n_dof, k) sparse spin modes of the 3D ``fibres`` (k,): column j is the
    fibre's unit axis (the direction of its chord) in every rotation
    vector of ``fibres[j]`` (explicit midpoints included), 0 elsewhere (fixed
    components skipped).  ``S.T @ f`` is the torque a load ``f`` puts on each
    spin: a load with a nonzero one has no equilibrium."""
    fibres = np.asarray(fibres, np.int64)
    _, _, axis = fibre_axes(model)
    col = np.full(len(axis), -1)
    col[fibres] = np.arange(len(fibres))
    rot, owner = _incidence_rotations(dofs, np.asarray(model.filament))
    c = np.broadcast_to(col[owner][:, None], rot.shape)
    vals = axis[owner]
    ok = (c >= 0) & (rot >= 0)
    rows, first = np.unique(rot[ok], return_index=True)      # a shared incidence once
    return sp.csc_matrix((vals[ok][first], (rows, c[ok][first])), shape=(dofs.n_dof, len(fibres)))


def fix_dofs(dofs, fixed):
    """``dofs`` with the dofs ``fixed`` (k,) fixed too (-1 everywhere) and the
    others renumbered in order; ``n_rot`` counts the rotation dofs left.
    Returns ``(DofMap, new (n_dof,))``, ``new`` the new number of every old
    dof (-1: fixed)."""
    keep = np.ones(dofs.n_dof, bool)
    keep[fixed] = False
    new = np.where(keep, np.cumsum(keep) - 1, -1)

    def renum(a):
        return None if a is None else np.where(a >= 0, new[np.maximum(a, 0)], -1)
    is_rot = np.zeros(dofs.n_dof, bool)
    is_rot[dofs.n_trans:dofs.n_trans + dofs.n_rot] = True
    out = DofMap(int(keep.sum()), int(keep[:dofs.n_trans].sum()), int((keep & is_rot).sum()),
                 renum(dofs.trans), renum(dofs.elem), renum(dofs.mid), renum(dofs.springs),
                 dofs.spring_k, dofs.spring_node, dofs.dim)
    return out, new


def remove_spins(model, dofs):
    """Fix the free spin of every :func:`spin_fibres` fibre (3D).

    The spin stores no energy and carries no force: fixing one rotation
    component of the fibre removes it and changes nothing else (the
    solution is the one with that component zero, energies and forces are
    those of every solution).  Returns ``(DofMap, fibres (k,))``; ``dofs``
    itself when there is no spin.  A load with a torque about a spinning
    fibre's axis (``spin_modes(model, dofs, fibres).T @ f`` nonzero, in the
    numbering of ``dofs``) has no equilibrium: check it before solving.
    """
    fibres, dof = spin_fibres(model, dofs)
    if not len(fibres):
        return dofs, fibres
    return fix_dofs(dofs, dof)[0], fibres
