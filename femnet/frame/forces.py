r"""Member forces and support reactions of a linear frame solution.

For element views ``d`` (e, 6) (global ``(ux, uy, th)_a, (ux, uy, th)_b``,
imposed displacements included) the end forces the nodes exert on an element
are ``f_e = K_e d_e = sum_r k_r F_r (F_r . d_e)``.  In the segment's local
axes (tangent ``t`` from a to b, normal ``n = (-t_y, t_x)``):

``axial_force``
    ``N = t . f_b``: tension positive (equals ``-t . f_a``)
``shear_force``
    ``V = n . f_b``: transverse force on the b end, along ``n``; the a end
    feels ``-V`` and ``V l = -(M_a + M_b)``
``moment``
    ``(M_a, M_b)``: moments the nodes apply to the segment's ends,
    counter-clockwise positive

The internal bending moment at arc length ``s`` from ``a`` is
``M(s) = -M_a + V_a s`` with ``V_a = -V``.  A node's reaction is the sum of
the end forces of its elements minus the load applied to it: zero at free
nodes (up to the solve residual), the support force at supported ones.
"""

import numpy as np


def element_end_forces(system, d):
    """(e, 6) global end forces ``K_e d_e`` of every element (springs included)."""
    p = system.k * np.einsum("eri,ei->er", system.F, d)
    return np.einsum("eri,er->ei", system.F, p)


def _b_ends(m, midpoints):
    """First element of the segments' b ends: 0 (one element per segment) or
    ``m`` (explicit midpoints: second halves follow the first)."""
    return m if midpoints else 0


def member_forces(system, d, m, midpoints=False):
    """``(axial (m,), shear (m,), moment (m, 2), end_forces (e, 6))`` of the
    ``m`` segments (with explicit ``midpoints`` their a ends are the first
    halves, their b ends the second halves: the same forces, the model is exact)."""
    fg = element_end_forces(system, d)
    mb = _b_ends(m, midpoints)
    t = system.t[mb:mb + m]
    nrm = np.column_stack([-t[:, 1], t[:, 0]])
    fb = fg[mb:mb + m, 3:5]
    return (np.einsum("ij,ij->i", fb, t), np.einsum("ij,ij->i", fb, nrm),
            np.column_stack([fg[:m, 2], fg[mb:mb + m, 5]]), fg)


def nodal_sums(segments, end_forces, n, midpoints=False):
    """``(force (n, 2), moment (n,))``: end forces of the segments summed per node."""
    m = len(segments)
    mb = _b_ends(m, midpoints)
    a, b = segments.T
    fa, fb = end_forces[:m], end_forces[mb:mb + m]
    force = np.zeros((n, 2))
    np.add.at(force, a, fa[:, 0:2])
    np.add.at(force, b, fb[:, 3:5])
    moment = np.bincount(a, fa[:, 2], minlength=n) + np.bincount(b, fb[:, 5], minlength=n)
    return force, moment


def frame_results(model, dofs, system, x, imposed, force, moment_applied=None):
    """Everything a solution file reports, from the solution vector ``x``.

    ``imposed`` the load's imposed end displacements
    (:func:`femnet.frame.energy.imposed_arrays`), ``force`` (n, 2) the applied
    nodal forces, ``moment_applied`` (n,) applied moments summed per node.
    Returns a dict: ``rotation`` (m, 2), ``axial_force``, ``shear_force`` (m,),
    ``moment`` (m, 2), ``stretch_energy``, ``bend_energy`` (m,),
    ``spring_energy`` (s,), ``reaction`` (n, 2), ``reaction_moment`` (n,),
    plus ``end_forces`` (e, 6) and element views ``d`` (e, 6).
    With explicit midpoints (2m segment elements) the segment ends are read
    from the half-elements next to them.
    """
    from femnet.frame.energy import element_displacements, spring_energies, view_energies
    m, n = len(model.segments), len(model.points)
    mid = dofs.mid is not None
    mb = _b_ends(m, mid)
    d = element_displacements(system.edofs, x, imposed)
    axial, shear, moment, fg = member_forces(system, d, m, mid)
    stretch, bend = view_energies(system, d, m, dofs.n_springs)
    node_f, node_m = nodal_sums(model.segments, fg, n, mid)
    fix = np.asarray(model.fix, bool)
    applied_m = np.zeros(n) if moment_applied is None else moment_applied
    return dict(rotation=np.column_stack([d[:m, 2], d[mb:mb + m, 5]]), axial_force=axial, shear_force=shear, moment=moment,
                stretch_energy=stretch, bend_energy=bend,
                spring_energy=spring_energies(dofs, x),
                reaction=np.where(fix[:, :2], node_f - force, 0.0),
                reaction_moment=np.where(fix[:, 2], node_m - applied_m, 0.0),
                end_forces=fg, d=d)
