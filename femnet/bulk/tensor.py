r"""Elastic tensor of one periodic network, 2D or 3D, from the unit Voigt strains on one factorization.

For the unit Voigt strains ``e_I`` (2D: xx, yy, xy; 3D: xx, yy, zz, yz, xz,
xy; engineering shears, :mod:`femnet.bulk.strain`) the solver finds the
fluctuations ``x_I`` (``K x_I = f_I``: 3 resp. 6 right-hand sides of one
factorization) and, with element views ``D_I = P x_I + d0_I``, the tensor
follows by polarisation:

.. math::

    C_{IJ} = \frac{1}{V} \sum_e D_{I,e}^T K_e D_{J,e},

``V`` the box area (2D) or volume (3D); symmetric by construction up to the
solve error (checked).  The energy per volume under a strain ``e`` is
``1/2 e^T C e``.

Affine bound.  The affine trial field (``w = 0``, every straight filament
rotated rigidly, in 3D by ``omega = t x (E t)``, which turns ``t`` by the
transverse part of ``E t``) costs exactly the stretching of every segment
under ``E``, :func:`affine_tensor`
``C_aff = (mu/V) sum_s l_s p_s p_s^T``, ``p_s = (t_i t_j)`` over the Voigt
pairs, so ``C <= C_aff`` in the matrix sense when every filament is straight
and every crosslink hinged (a ball joint in 3D: each filament its own
rotation).  Kinked filaments (contracted segments, the shared midpoint node
of 3D capture crosslinks) or welded/spring joints make that trial field
inadmissible; the rigorous bound is then the *rotation-relaxed* affine
tensor :func:`affine_trial_tensor` (translations affine, rotations
minimised: a second, smaller solve), equal to ``C_aff`` for straight hinged
filaments.  Hinged networks are checked against ``C_aff`` first and against
the relaxed tensor only if that fails; others against the relaxed tensor.

Zero modes.  Pruning leaves every filament with two crosslinks, but rigid
sub-clusters hinged to the backbone at a single crosslink (e.g. a triangle
of filaments) still rotate freely: the stiffness matrix is singular although
the strain loads are orthogonal to its null space (``z^T f = -sum (P z)^T
K_e d0 = 0`` because ``K_e P z = 0``).  The energies are then still well
defined.  When the solver's probe reports a zero mode the system is solved
with ``K + eps diag(K)`` (``eps = 1e-12``) and refined against the true
``K`` to a scaled residual ``<= 1e-10``; the network is marked
``regularized`` (its moduli are valid: the same symmetry and affine-bound
checks apply).  The probe also fires without true zero modes when the
stiffness contrast is extreme (stiff bending with segments ~1e-6 long), the
same treatment applies.  In 3D every straight filament between ball joints
spins freely about its axis (:func:`femnet.frame.nullspace.remove_spins`):
the strain loads carry no torque on a spin (the same argument), so one
rotation component per spinning filament is fixed before factorizing and
the count is reported (``n_spins``).  A network whose tensor has a zero
eigenvalue (a mechanism accommodates a macroscopic strain, e.g. the square
lattice in shear, the hinged simple-cubic lattice in any shear) is marked
``floppy``.
"""

from dataclasses import dataclass, replace
from functools import reduce

import numpy as np

from femnet.errors import FemnetError, IllConditionedError
from femnet.frame.assembly import ElementSystem
from femnet.frame.dofs import model_dim
from femnet.frame.energy import column_energies
from femnet.frame.factorized import all_hinged, factorize
from femnet.frame.factorized import solve_regularized
from femnet.frame.graph import component_roots
from femnet.frame.nullspace import fix_dofs
from femnet.frame.response import compile_model
from femnet.bulk.strain import (VOIGT_LABELS, imposed_displacements, strain_projection, strain_rhs,
                                unit_strains)
from femnet.solvers.auto import AUTO_SOLVER
from femnet.solvers.base import DEFAULT_SOLVER
#: relative asymmetry of C tolerated (solve error in the energies; 1e-7 rejected
#: 3 of 16 networks at lambda/L = 0.089, L/l_c = 20 whose residual met 1e-10)
SYM_TOL = 1e-5
#: smallest eigenvalue of C / largest of C_aff below which the network is floppy
FLOPPY_C_TOL = 1e-10
#: affine bound: smallest eigenvalue of C_bound - C / largest of C_bound tolerated
BOUND_TOL = 1e-7


@dataclass
class BulkSolution:
    """Tensor and energies of one network.

    ``C`` (n_voigt, n_voigt) Voigt tensor (3 x 3 in 2D, 6 x 6 in 3D, order
    :data:`~femnet.bulk.strain.VOIGT_LABELS`, engineering shears, force per
    length in 2D, per area in 3D); ``C_aff`` the exact affine (stretching)
    tensor of the same network; ``stretch``/``twist``/``total``
    (n_voigt,) energies per volume under the unit strains (``twist`` 0 in
    2D; bending is ``total - stretch - twist``, rotational springs included);
    ``status`` ``ok`` | ``regularized`` | ``floppy``; ``bound`` the tensor the
    affine bound was checked against (``"affine"``: ``C_aff``;
    ``"relaxed"``: ``C_relaxed``, :func:`affine_trial_tensor`); ``n_spins``
    filament spins removed (3D).
    """

    C: np.ndarray
    C_aff: np.ndarray
    stretch: np.ndarray
    total: np.ndarray
    area: float                  #: box area (2D) or volume (3D)
    residual: float
    status: str = "ok"
    n_dof: int = 0
    X: np.ndarray | None = None
    twist: np.ndarray | None = None
    dim: int = 2
    n_spins: int = 0
    bound: str = "affine"
    C_relaxed: np.ndarray | None = None

    @property
    def volume(self):
        return self.area

    @property
    def voigt(self):
        """Labels of the Voigt components."""
        return VOIGT_LABELS[self.dim]

    @property
    def sfrac(self):
        """(n_voigt,) stretching fraction under each unit strain (twist counts with bending)."""
        return self.stretch / self.total

    @property
    def sfrac_shear(self):
        """Stretching fraction under the shears together: ``sum stretch / sum total``
        over the shear columns (2D: the xy column alone, ``sfrac[2]``)."""
        s = slice(self.dim, None)
        return float(np.sum(self.stretch[s]) / np.sum(self.total[s]))


def pin_one_per_cluster(net):
    """Copy of a :class:`~femnet.network.model.Network` with the translations of
    one node per cluster pinned (``boundary``); ``compile_model(net,
    hold_clusters=True)`` holds the same on the dof map of any model."""
    boundary = np.zeros(net.n_nodes, bool)
    boundary[component_roots(net.n_nodes, *net.segments.T)] = True
    return replace(net, boundary=boundary)


def bulk_dofs(net):
    """``(DofMap, n_spins)`` of a periodic ``net`` (2D or 3D) ready for the
    strain solves: the dofs of ``compile_model(net, hold_clusters=True)``
    (one node per cluster held, in 3D one rotation component of every
    spinning filament fixed).  In 2D the map equals ``make_dofs`` of
    :func:`pin_one_per_cluster` (same numbering)."""
    model = compile_model(net, hold_clusters=True)
    return model.dofs, len(model.spins)


def segment_lengths(v):
    """(m,) lengths of (m, dim) vectors (``hypot`` of the components, 2D as before)."""
    return reduce(np.hypot, np.asarray(v, dtype=float).T)


def box_volume(net):
    """Area (2D) or volume (3D) of the periodic box of ``net``."""
    dim = model_dim(net)
    box = np.asarray(net.box, dtype=float).ravel()
    if len(box) < dim or not np.all(box[:dim] > 0):
        raise FemnetError(f"a {dim}D periodic network needs {dim} positive box sides, not {box.tolist()}")
    return float(np.prod(box[:dim]))


def affine_tensor(net, volume=None):
    """Exact affine (stretching) tensor (n_voigt, n_voigt) of one network, 2D or 3D.

    ``C_aff = (mu / V) sum_s l_s p_s p_s^T`` with ``p_s`` the
    :func:`~femnet.bulk.strain.strain_projection` of the segment tangent
    (engineering shears; ``mu`` scalar or (m,)); ``volume`` defaults to the box.
    Its isotropic projection is exactly ``G = rho mu / 15``, ``K = rho mu / 9``
    in 3D (``rho = sum l / V``, any orientations; 2D: ``rho mu / 8``, ``rho mu / 4``
    only for isotropic ones), see :mod:`femnet.bulk.moduli`.
    """
    v = net.segment_vectors()
    l = segment_lengths(v)
    p = strain_projection(v / l[:, None])
    V = box_volume(net) if volume is None else float(volume)
    return np.einsum("s,si,sj->ij", net.mu / V * l, p, p) if np.ndim(net.mu) else \
        net.mu / V * np.einsum("s,si,sj->ij", l, p, p)


def _element_views(X, edofs, d0):
    """(k, e, 2 w) element values ``P x + d0`` (``d0`` (k, m, 2 w) on the first ``m`` elements)."""
    D = np.where(edofs[None] >= 0, X.T[:, np.maximum(edofs, 0)], 0.0)
    D[:, :d0.shape[1]] += d0
    return D


def _polarise(K_e, D, volume):
    """(k, k) ``(1/V) D_I^T K_e D_J`` summed over elements."""
    KD = np.einsum("eij,kej->kei", K_e, D)
    return np.einsum("kei,lei->kl", D, KD) / volume


def affine_trial_tensor(net, dofs, system, d0, volume, solver=DEFAULT_SOLVER):
    """Rotation-relaxed affine tensor: translations affine (``w = 0``), every
    rotation dof minimised, an upper bound of ``C`` for any network.

    ``system`` the :class:`~femnet.frame.assembly.ElementSystem` of ``dofs``,
    ``d0`` (n_voigt, m, 2 w) the unit strains' imposed displacements.  One
    factorization of the rotation block.  Equals :func:`affine_tensor` when
    every filament is straight and every crosslink a hinge/ball joint.
    """
    rdofs, new = fix_dofs(dofs, np.arange(dofs.n_trans))
    edofs = np.where(system.edofs >= 0, new[np.maximum(system.edofs, 0)], -1)
    Kr = ElementSystem(system.F, system.k, system.t, system.lengths, edofs, rdofs.n_dof,
                       coords=None if system.coords is None else system.coords[dofs.n_trans:])
    B = strain_rhs(system.Ke, edofs, d0, rdofs.n_dof)
    if (solver if isinstance(solver, str) else solver[0]) == "auto":
        solver = DEFAULT_SOLVER      # rotations couple only along fibres: no 3D fill to avoid
    X, _, _ = solve_regularized(Kr, B, solver)
    return _polarise(system.Ke, _element_views(X, edofs, d0), volume)


def tie_rotation_tensor(net, relax=False, solver=AUTO_SOLVER):
    r"""(3, 3) energy per volume of a rigid rotation of a 3D network with tied
    crosslinks: ``1/2 w^T R w`` for the small rotation vector ``w`` (radians;
    ``R`` in the units of ``C``, force per area).

    The nodes turn rigidly (translations ``w x r``, every rotation ``w``);
    a tied segment end sits ``end_offset`` from its node and moves with the
    node's translation, so it lags the exact rigid motion by ``w x offset``
    and the segment deforms by ``-(w x o_a, 0, w x o_b, 0)``: ``R = 0`` for
    a network without end offsets (the exact model), ``O(mu D^2 / l)`` per
    crosslink with the capture distance ``D`` (docs/3d.md, "Tie rotation
    error").  ``relax=False``: the rigid motion itself (what a free network
    and AMG's near-null space see); ``relax=True``: minimised over the
    periodic fluctuations (one factorization, three right-hand sides, on
    the dofs of :func:`bulk_dofs`).
    """
    if model_dim(net) != 3:
        raise FemnetError(f"net: the tie rotation error is a 3D quantity, got a {model_dim(net)}D network")
    volume = box_volume(net)
    model = compile_model(net, hold_clusters=True)
    dofs, K = model.dofs, model.system
    w = dofs.end_width
    d0 = np.zeros((3, net.n_segments, 2 * w))
    off = getattr(net, "end_offset", None)
    if off is not None:
        axes = np.eye(3)[:, None, None, :]                             # (3, 1, 1, 3)
        lag = -np.cross(axes, np.asarray(off, dtype=float)[None])      # (3, m, 2, 3)
        d0[:, :, 0:3], d0[:, :, w:w + 3] = lag[:, :, 0], lag[:, :, 1]
    X = np.zeros((dofs.n_dof, 3))
    if relax and off is not None:
        X, _ = factorize(model, solver, columns=3, regularize=True).solve_columns(
            strain_rhs(K.Ke, K.edofs, d0, dofs.n_dof))
    W = _polarise(K.Ke, _element_views(X, K.edofs, d0), volume)
    return 0.5 * (W + W.T)


def elastic_tensor(net, solver=AUTO_SOLVER, keep_solution=False, prepared=None):
    """Full elastic tensor of a periodic network, 2D (3 x 3) or 3D (6 x 6), from
    the unit Voigt strains on one factorization.

    ``net``: any frame model with ``points`` (n, dim), ``segments``,
    ``filament``, ``fix``, ``joint``, ``k_theta``, ``mu``, ``kappa`` (3D:
    optional ``kappa_t``), ``shift`` (m, dim) and ``box`` (dim,) (e.g.
    :class:`~femnet.network.model.Network`).  ``solver``: a name or
    ``(name, options)`` of :func:`~femnet.solvers.base.make_solver`; the
    default ``auto`` is CHOLMOD in 2D and, in 3D, CHOLMOD or AMG-CG by the
    measured crossover for the 6 columns (:mod:`femnet.solvers.auto`).
    ``prepared``: a :class:`~femnet.frame.factorized.Factorization` of
    ``compile_model(net, hold_clusters=True)`` (e.g. the backbone's,
    :attr:`femnet.bulk.backbone.BackboneReport.system`), used instead of
    factoring again.  Returns :class:`BulkSolution`.
    Raises :class:`FemnetError` for a network without box, and
    :class:`IllConditionedError` if a check fails.
    """
    if net.box is None or net.shift is None:
        raise FemnetError("bulk moduli need a periodic network (box and shift)")
    if net.n_segments == 0:
        raise FemnetError("network has no segments")
    dim = model_dim(net)
    volume = box_volume(net)
    m = net.n_segments
    d0 = imposed_displacements(net, unit_strains(dim))
    nv = len(d0)
    if prepared is not None:
        fz = prepared
        dofs = compile_model(net, hold_clusters=True).dofs
        if fz.dofs.n_dof != dofs.n_dof or not np.array_equal(fz.dofs.elem, dofs.elem):
            raise FemnetError("argument prepared: its dofs are not the bulk dofs of net")
    else:
        # element form: its products K x are far more accurate than an assembled
        # CSR matrix when stiffnesses span many decades (no cancellation between
        # neighbouring elements' large entries), which the residual checks need
        fz = factorize(compile_model(net, hold_clusters=True), solver, columns=nv, regularize=True)
    dofs, K, n_spins = fz.dofs, fz.system, len(fz.model.spins)
    K_e, edofs = K.Ke, K.edofs
    B = strain_rhs(K_e, edofs, d0, dofs.n_dof)
    X, info = fz.solve_columns(B, regularize=True)
    res, status = float(np.max(info.residual, initial=0)), fz.status
    D = _element_views(X, edofs, d0)                                   # (n_voigt, e, 2 w)
    W = _polarise(K_e, D, volume)
    asym = np.max(np.abs(W - W.T)) / max(np.max(np.abs(W)), 1e-300)
    if asym > SYM_TOL:
        raise IllConditionedError(f"elastic tensor asymmetric by {asym:.1e}: solve not converged")
    C = 0.5 * (W + W.T)
    imposed = (np.tile(np.arange(m), nv), np.repeat(np.arange(nv), m), d0.reshape(nv * m, -1))
    e = column_energies(K, X, imposed, m, dofs.n_springs)
    stretch, twist = e["stretch"].sum(axis=0) / volume, e["twist"].sum(axis=0) / volume
    total = np.diagonal(W).copy() * 0.5
    C_aff = affine_tensor(net, volume)
    scale = np.linalg.eigvalsh(C_aff).max()
    bound, C_rel = "affine", None
    ok = all_hinged(net, dofs) and np.linalg.eigvalsh(C_aff - C).min() >= -BOUND_TOL * scale
    if not ok:      # kinked filaments or moment-carrying joints: the rigorous relaxed bound
        bound = "relaxed"
        C_rel = affine_trial_tensor(net, dofs, K, d0, volume, solver)
        gap = np.linalg.eigvalsh(C_rel - C).min()
        if gap < -BOUND_TOL * np.linalg.eigvalsh(C_rel).max():
            raise IllConditionedError(f"measured tensor exceeds the affine bound ({gap:.2e}): solve error")
    if np.linalg.eigvalsh(C).min() < FLOPPY_C_TOL * scale:
        status = "floppy"
    return BulkSolution(C=C, C_aff=C_aff, stretch=stretch, total=total, area=volume,
                        residual=res, status=status, n_dof=dofs.n_dof,
                        X=X if keep_solution else None, twist=twist, dim=dim, n_spins=n_spins,
                        bound=bound, C_relaxed=C_rel)
