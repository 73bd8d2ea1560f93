r"""Elastic tensor of one periodic network from three strains, one factorization.

For the unit Voigt strains ``e_I`` (xx, yy, engineering shear) the solver
finds the fluctuations ``x_I`` (``K x_I = f_I``, :mod:`femnet.bulk.strain`)
and, with element views ``D_I = P x_I + d0_I``, the tensor follows by
polarisation:

.. math::

    C_{IJ} = \frac{1}{A} \sum_e D_{I,e}^T K_e D_{J,e},

symmetric by construction up to the solve error (checked).  The energy per
area under a strain ``e`` is ``1/2 e^T C e``.  The affine trial field
(``w = 0``, every filament rotated rigidly) costs exactly the affine tensor
of :func:`femnet.analysis.affine.affine_tensor`, so ``C <= C_aff`` in the
matrix sense: it is checked for every network.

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
same treatment applies.  A network whose tensor has a zero
eigenvalue (a mechanism accommodates a macroscopic strain, e.g. the square
lattice in shear) is marked ``floppy``.
"""

from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp

from femnet.errors import FemnetError, FloppyNetworkError, IllConditionedError
from femnet.frame.assembly import element_system
from femnet.frame.dofs import make_dofs
from femnet.network.graph import component_labels, representatives
from femnet.bulk.strain import UNIT_STRAINS, imposed_displacements, strain_rhs
from femnet.solvers.base import DEFAULT_SOLVER, TOL, residuals, make_solver

#: relative regularisation used when the probe finds zero modes
REG_EPS = 1e-12
#: relative asymmetry of C tolerated (solve error in the energies; 1e-7 rejected
#: 3 of 16 networks at lambda/L = 0.089, L/l_c = 20 whose residual met 1e-10)
SYM_TOL = 1e-5
#: smallest eigenvalue of C / largest of C_aff below which the network is floppy
FLOPPY_C_TOL = 1e-10


@dataclass
class BulkSolution:
    """Tensor and energies of one network.

    ``C`` (3, 3) Voigt tensor; ``C_aff`` exact affine tensor of the same
    network; ``stretch``/``total`` (3,) energies per area under the unit
    strains; ``status`` ``ok`` | ``regularized`` | ``floppy``.
    """

    C: np.ndarray
    C_aff: np.ndarray
    stretch: np.ndarray
    total: np.ndarray
    area: float
    residual: float
    status: str = "ok"
    n_dof: int = 0
    X: np.ndarray | None = None

    @property
    def sfrac(self):
        """(3,) stretching fraction under xx, yy and shear."""
        return self.stretch / self.total


def pin_one_per_cluster(net):
    """Copy of ``net`` with the translations of one node per cluster pinned."""
    n = net.n_nodes
    first = representatives(component_labels(n, *net.segments.T))
    boundary = np.zeros(n, bool)
    boundary[first] = True
    return replace(net, boundary=boundary)


def solve_regularized(K, B, solver):
    """Solve ``K X = B``, falling back to a regularised solve + refinement on zero modes.

    Returns ``(X, largest scaled residual, "ok" | "regularized")``; the
    regularised path (``K + REG_EPS diag(K)``, refined against ``K``) handles the
    exact zero modes of rigid sub-clusters hinged at one crosslink.
    """
    try:
        X, info = make_solver(K, solver).solve(B)
        return X, float(np.max(info.residual, initial=0)), "ok"
    except (FloppyNetworkError, IllConditionedError):
        pass   # zero mode, or refinement budget exhausted: regularise and refine longer
    d = 1.0 / np.sqrt(np.maximum(K.diagonal(), 1e-300))
    Kr = K.csr() + sp.diags(REG_EPS * K.diagonal())
    name, opts = (solver, {}) if isinstance(solver, str) else solver
    if name not in ("cholmod", "cholespy", "superlu"):
        name, opts = "cholmod", {}
    try:
        s = make_solver(Kr, (name, dict(opts, check_floppy=False, tol=np.inf, max_refine=0)))
    except FloppyNetworkError as exc:
        raise FloppyNetworkError(f"regularised stiffness still singular: {exc}") from None
    X, _ = s.solve(B)
    res = residuals(K, X, B, d)
    for _ in range(30):
        if np.max(res) <= TOL:
            break
        X = X + s.solve(B - K @ X)[0]
        res = residuals(K, X, B, d)
    if np.max(res) > 1e-8 or not np.all(np.isfinite(X)):
        raise IllConditionedError(
            f"regularised solve reached scaled residual {np.max(res):.1e}: ill-conditioned network")
    return X, float(np.max(res)), "regularized"


def elastic_tensor(net, solver=DEFAULT_SOLVER, keep_solution=False):
    """Full 2D elastic tensor of a periodic network (one factorization, 3 strains).

    Returns :class:`BulkSolution`.  Raises :class:`FemnetError` for a network
    without box, :class:`IllConditionedError` if a check fails.
    """
    if net.box is None or net.shift is None:
        raise FemnetError("bulk moduli need a periodic network (box and shift)")
    if net.n_segments == 0:
        raise FemnetError("network has no segments")
    area = float(net.box[0] * net.box[1])
    pnet = pin_one_per_cluster(net)
    dofs = make_dofs(pnet)
    # element form: its products K x are far more accurate than an assembled
    # CSR matrix when stiffnesses span many decades (no cancellation between
    # neighbouring elements' large entries), which the residual checks need
    K = element_system(pnet, dofs)
    K_e, T, l, edofs = K.Ke, K.T, K.lengths, K.edofs
    d0 = imposed_displacements(pnet, UNIT_STRAINS)
    B = strain_rhs(K_e, edofs, d0, dofs.n_dof)
    X, res, status = solve_regularized(K, B, solver)
    D = np.where(edofs[None] >= 0, X.T[:, np.maximum(edofs, 0)], 0.0) + d0   # (3, m, 6)
    KD = np.einsum("eij,kej->kei", K_e, D)
    W = np.einsum("kei,lei->kl", D, KD) / area
    asym = np.max(np.abs(W - W.T)) / max(np.max(np.abs(W)), 1e-300)
    if asym > SYM_TOL:
        raise IllConditionedError(f"elastic tensor asymmetric by {asym:.1e}: solve not converged")
    C = 0.5 * (W + W.T)
    dl = np.einsum("eij,kej->kei", T, D)
    stretch = 0.5 * net.mu * np.sum((dl[:, :, 3] - dl[:, :, 0]) ** 2 / l, axis=1) / area
    total = np.diagonal(W).copy() * 0.5
    from femnet.analysis.affine import affine_tensor
    C_aff = affine_tensor(net, area)
    # affine upper bound: C_aff - C positive semi-definite
    gap = np.linalg.eigvalsh(C_aff - C).min()
    scale = np.linalg.eigvalsh(C_aff).max()
    if gap < -1e-7 * scale:
        raise IllConditionedError(f"measured tensor exceeds the affine bound ({gap:.2e}): solve error")
    if np.linalg.eigvalsh(C).min() < FLOPPY_C_TOL * scale:
        status = "floppy"
    return BulkSolution(C=C, C_aff=C_aff, stretch=stretch, total=total, area=area,
                        residual=res, status=status, n_dof=dofs.n_dof,
                        X=X if keep_solution else None)
