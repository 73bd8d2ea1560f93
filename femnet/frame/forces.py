r"""Member forces and support reactions of a linear frame solution, 2D and 3D.

For element views ``d`` (e, 2 w) (global end values, imposed displacements
included; ``w`` = 3 in 2D, 6 in 3D, :mod:`femnet.frame.dofs`) the end forces
the nodes exert on an element are ``f_e = K_e d_e = sum_r k_r F_r (F_r . d_e)``
(e, 2 w): ``(fx, fy, m)_a, (fx, fy, m)_b`` in 2D, ``(fx, fy, fz, mx, my,
mz)_a, (...)_b`` in 3D.  With the segment's tangent ``t`` from a to b:

``axial_force`` (m,), both dimensions
    ``N = t . f_b``: tension positive (equals ``-t . f_a``)

2D, in the local axes ``(t, n)``, ``n = (-t_y, t_x)``:

``shear_force`` (m,)
    ``V = n . f_b``: transverse force on the b end, along ``n``; the a end
    feels ``-V`` and ``V l = -(M_a + M_b)``
``moment`` (m, 2)
    ``(M_a, M_b)``: moments the nodes apply to the segment's ends,
    counter-clockwise positive

The internal bending moment at arc length ``s`` from ``a`` is
``M(s) = -M_a + V_a s`` with ``V_a = -V``.

3D, in global axes:

``torque`` (m,)
    ``T = t . m_b``: the moment on the b end about the tangent (equals
    ``-t . m_a``; the twist ``phi_b - phi_a = T l / kappa_t``)
``end_force``, ``end_moment`` (m, 2, 3)
    force and moment the nodes exert on the segment's a end (``[:, 0]``) and
    b end (``[:, 1]``)

A node's reaction is the sum of the end forces of its elements minus the
load applied to it: zero at free nodes (up to the solve residual), the
support force at supported ones.
"""

import numpy as np


def element_end_forces(system, d):
    """(e, 2 w) global end forces ``K_e d_e`` of every element (springs included)."""
    p = system.k * np.einsum("eri,ei->er", system.F, d)
    return np.einsum("eri,er->ei", system.F, p)


def _b_ends(m, midpoints):
    """First element of the segments' b ends: 0 (one element per segment) or
    ``m`` (explicit midpoints: second halves follow the first)."""
    return m if midpoints else 0


def member_forces(system, d, m, midpoints=False):
    """``(members, end_forces (e, 2 w))`` of the ``m`` segments: ``members`` a
    dict of ``axial_force`` and, in 2D, ``shear_force``, ``moment`` (m, 2), in
    3D ``torque``, ``end_force``, ``end_moment`` (m, 2, 3) (module docstring).
    With explicit ``midpoints`` the a ends are the first halves', the b ends
    the second halves' (the same forces, the model is exact)."""
    fg = element_end_forces(system, d)
    mb = _b_ends(m, midpoints)
    t = system.t[mb:mb + m]
    dim, w = t.shape[1], fg.shape[1] // 2
    fa, fb = fg[:m], fg[mb:mb + m]
    out = {"axial_force": np.einsum("ij,ij->i", fb[:, w:w + dim], t)}
    if dim == 2:
        nrm = np.column_stack([-t[:, 1], t[:, 0]])
        out.update(shear_force=np.einsum("ij,ij->i", fb[:, 3:5], nrm),
                   moment=np.column_stack([fa[:, 2], fb[:, 5]]))
    else:
        out.update(torque=np.einsum("ij,ij->i", fb[:, w + dim:], t),
                   end_force=np.stack([fa[:, :dim], fb[:, w:w + dim]], axis=1),
                   end_moment=np.stack([fa[:, dim:w], fb[:, w + dim:]], axis=1))
    return out, fg


def nodal_sums(segments, end_forces, n, midpoints=False):
    """``(force (n, dim), moment (n,) in 2D or (n, 3) in 3D)``: end forces of
    the segments summed per node (the dimension read off ``end_forces``
    (e, 2 w): ``w`` = 3 in 2D, 6 in 3D)."""
    m = len(segments)
    mb = _b_ends(m, midpoints)
    a, b = segments.T
    fa, fb = end_forces[:m], end_forces[mb:mb + m]
    w = end_forces.shape[1] // 2
    dim = 2 if w == 3 else 3
    force = np.zeros((n, dim))
    np.add.at(force, a, fa[:, :dim])
    np.add.at(force, b, fb[:, w:w + dim])
    moment = np.column_stack([np.bincount(a, fa[:, c], minlength=n) +
                              np.bincount(b, fb[:, w + c], minlength=n) for c in range(dim, w)])
    return force, (moment[:, 0] if dim == 2 else moment)


def frame_results(model, dofs, system, x, imposed, force, moment_applied=None):
    """Everything a solution file reports, from the solution vector ``x``.

    ``imposed`` the load's imposed end displacements
    (:func:`femnet.frame.energy.imposed_arrays`), ``force`` (n, dim) the
    applied nodal forces, ``moment_applied`` (n,) (2D) or (n, 3) (3D)
    applied moments summed per node.  Returns a dict: ``rotation`` (m, 2)
    (2D) or (m, 2, 3) (3D: the rotation vectors of the a and b ends), the
    :func:`member_forces`, ``stretch_energy``, ``bend_energy`` (m,),
    ``twist_energy`` (m,) (3D; None in 2D), ``spring_energy`` (p,),
    ``reaction`` (n, dim), ``reaction_moment`` (n,) or (n, 3), plus
    ``end_forces`` (e, 2 w) and element views ``d`` (e, 2 w).  With explicit
    midpoints (2m segment elements) the segment ends are read from the
    half-elements next to them.
    """
    from femnet.frame.energy import element_displacements, spring_energies, view_energies
    m, n = len(model.segments), len(model.points)
    dim, w = dofs.dim, dofs.end_width
    mid = dofs.mid is not None
    mb = _b_ends(m, mid)
    d = element_displacements(system.edofs, x, imposed)
    members, fg = member_forces(system, d, m, mid)
    stretch, bend, twist = view_energies(system, d, m, dofs.n_springs)
    node_f, node_m = nodal_sums(model.segments, fg, n, mid)
    fix = np.asarray(model.fix, bool)
    applied_m = np.zeros(node_m.shape) if moment_applied is None else moment_applied
    rotation = np.stack([d[:m, dim:w], d[mb:mb + m, w + dim:]], axis=1)
    clamped = fix[:, dim] if dim == 2 else fix[:, dim:]
    return dict(members, rotation=rotation[:, :, 0] if dim == 2 else rotation,
                stretch_energy=stretch, bend_energy=bend, twist_energy=twist,
                spring_energy=spring_energies(dofs, x),
                reaction=np.where(fix[:, :dim], node_f - force, 0.0),
                reaction_moment=np.where(clamped, node_m - applied_m, 0.0),
                end_forces=fg, d=d)
