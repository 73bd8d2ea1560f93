r"""Stability of equilibria along a path: the inertia of the tangent, its lowest mode,
critical points located and classified, and the switch to the stable branch.

An equilibrium of a conservative frame (dead loads, imposed displacements) is
stable when its tangent ``K_t`` is positive definite, and the number of its
negative eigenvalues (its *inertia*) counts the independent directions in which
it is not.  The inertia is read off the scaled tangent ``S = D^{-1/2} K_t
D^{-1/2}`` (``D`` the diagonal of the material tangent: eigenvalues of ``S``
are dimensionless, and by Sylvester's law its inertia is that of ``K_t``):
a Cholesky factorization of ``S + ZERO I`` that succeeds means none;
otherwise the eigenvalues of ``S`` nearest zero by shift-invert Lanczos (the LU
factor of ``S``), or all of them for small frames (:data:`DENSE`).  An eigenvalue
below ``-ZERO`` counts as negative (``ZERO`` is the regularisation the
minimisation adds to every factorization, far below the bending eigenvalues of
slender members, ``~12 kappa / (mu l^2)``).

Where the inertia grows between two converged states a critical point lies
between them: :func:`locate` finds where the lowest eigenvalue ``mu`` crosses
zero (Brent's method on ``mu`` along the path), and :func:`classify` tells a
*limit point* (the load has a component along the critical mode ``phi``: the
load factor turns) from a *bifurcation* (``phi`` orthogonal to the load rate
``q = -dR/dlam``: another branch crosses).  :func:`switch_branch` leaves an
unstable state along ``+-phi`` and minimises the potential at the same load:
the stable branch of a supercritical bifurcation (a column buckling).
"""

from dataclasses import dataclass
import warnings

import numpy as np
import scipy.linalg as la
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from femnet.errors import FemnetError, FloppyNetworkError
from femnet.nonlinear.corotational3d import end_layout, frame_dim
from femnet.solvers.base import make_solver

#: scaled eigenvalues below ``-ZERO`` are negative; ``S + ZERO I`` is what Cholesky tests
ZERO = 1e-12
#: frames up to this many dofs get their whole spectrum (dense); larger ones the few
#: eigenvalues nearest zero (shift-invert Lanczos)
DENSE = 400
#: a critical mode whose scaled projection on the load rate is below this is a
#: bifurcation (the perfect column: 1e-16), above it a limit point
BIFURCATION_COS = 1e-3


@dataclass
class Spectrum:
    """The bottom of the spectrum of the scaled tangent at one state.

    ``negative`` its inertia (eigenvalues below ``-ZERO``), ``values`` (k,) its lowest
    eigenvalues found, ascending (those nearest zero: every negative one and the
    lowest positive one; empty where only positive definiteness was tested),
    ``vectors`` (n_dof, k) their eigenvectors in the frame's dofs (``D^{-1/2} v``),
    ``scale`` the square roots of ``D`` (to scale other vectors alike), ``material``
    the scaled material tangent.
    """

    negative: int
    values: np.ndarray
    vectors: np.ndarray | None
    scale: np.ndarray
    material: object = None

    @property
    def stable(self):
        return self.negative == 0

    def value(self, i=0):
        """The ``i``-th lowest eigenvalue (NaN where not computed)."""
        return float(self.values[i]) if i < len(self.values) else np.nan

    def vector(self, i=0):
        return self.vectors[:, i] if self.vectors is not None and i < self.vectors.shape[1] else None

    @property
    def lowest(self):
        return self.value(0)

    @property
    def mode(self):
        return self.vector(0)


def _scaled(frame, st):
    K = frame.tangent(st)
    d = frame.material_diagonal(K)
    d = np.where(d > 0, d, max(float(d.max(initial=0.0)), 1.0) * 1e-300)
    s = 1.0 / np.sqrt(d)
    A = K.csr()
    S = sp.csc_matrix(A.multiply(s[:, None]).multiply(s[None, :]))
    return S, np.sqrt(d)


#: eigenpairs kept of a dense spectrum
KEEP = 8


def spectrum(frame, st, mode=True):
    """:class:`Spectrum` of the tangent of ``frame`` at the state ``st``; ``mode``:
    also the lowest eigenpairs (else only the inertia where Cholesky decides it)."""
    n = frame.n_dof
    if n == 0:
        return Spectrum(0, np.array([np.inf]), None, np.ones(0))
    S, root = _scaled(frame, st)
    S = (S + S.T) * 0.5
    M = None
    if mode:
        s = 1.0 / root
        M = sp.csr_matrix(frame.tangent(st, material_only=True).csr().multiply(s[:, None]).multiply(s[None, :]))
    if n <= DENSE:
        w, V = la.eigh(S.toarray())
        neg = int(np.sum(w < -ZERO))
        k = min(n, max(KEEP, neg + 1))
        return Spectrum(neg, w[:k], V[:, :k] / root[:, None] if mode else None, root, M)
    try:
        chol = make_solver(S + ZERO * sp.identity(n, format="csc"),
                           ("cholmod", dict(check_floppy=False, tol=np.inf, max_refine=0)))
    except FloppyNetworkError:
        chol = None
    if chol is not None and not mode:
        return Spectrum(0, np.zeros(0), None, root)
    if chol is not None:
        op = sla.LinearOperator((n, n), matvec=lambda b: chol.solve(np.asarray(b).reshape(-1))[0],
                                dtype=float)
        k = 1
    else:
        op = sla.LinearOperator((n, n), matvec=sla.splu(S).solve, dtype=float)
        k = min(6, n - 1)
    while True:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            w, V = sla.eigsh(S, k=k, sigma=0.0, which="LM", OPinv=op, v0=np.ones(n))
        order = np.argsort(w)
        w, V = w[order], V[:, order]
        neg = int(np.sum(w < -ZERO))
        if chol is not None or neg < k or k >= n - 1:
            return Spectrum(0 if chol is not None else neg, w, V / root[:, None], root, M)
        k = min(2 * k, n - 1)


def load_cosine(spec, q):
    """``|phi . q| / (|phi| |q|)`` in the scaled dofs: how far the critical mode
    ``spec.mode`` lies along the load rate ``q`` (n_dof,)."""
    v, g = spec.mode * spec.scale, q / spec.scale
    den = np.linalg.norm(v) * np.linalg.norm(g)
    return float(abs(v @ g) / den) if den > 0 else 0.0


def classify(spec, q):
    """``"bifurcation"`` or ``"limit point"`` of a critical point with spectrum ``spec``
    (its lowest mode the critical one) and load rate ``q``."""
    return "bifurcation" if load_cosine(spec, q) < BIFURCATION_COS else "limit point"


def locate(evaluate, a, b, rtol=1e-9, max_iter=60):
    """The parameter ``t`` in ``(a, b)`` where the lowest eigenvalue ``mu(t)`` changes
    sign (``mu(a) mu(b) < 0``), by Brent's method; ``evaluate(t) -> mu`` converges
    the state at ``t`` (the caller keeps the states).  Returns ``t``."""
    from scipy.optimize import brentq
    return float(brentq(evaluate, a, b, xtol=rtol * max(abs(a), abs(b), 1e-300), rtol=4 * np.finfo(float).eps,
                        maxiter=max_iter))


def mode_step(frame, mode):
    """``mode`` scaled so that the element it translates most moves by that element's
    reference length (a buckling mode grows to that size)."""
    dd = frame.gather(mode)[:, end_layout(frame_dim(frame))[0]]
    amp = np.abs(dd).max(axis=1)
    e = int(np.argmax(amp))
    if amp[e] > 0:
        return mode * (float(frame.l0[e]) / float(amp[e]))
    return mode * (float(frame.l0.min()) / max(float(np.abs(mode).max()), 1e-300))


def switch_branch(frame, x, lam, spec, minimise):
    """A stable equilibrium at ``lam`` reached from the unstable state ``x`` along the
    critical mode ``spec.mode``: the start of lowest potential among ``x +- s v``
    (``v`` = :func:`mode_step`, ``s`` = 1e-3 .. 0.3; of equal potentials the ``+``
    side), then ``minimise(y) -> (x, state)`` (Newton minimising the potential).
    Returns ``(x, state, sign)``; raises :class:`~femnet.errors.FemnetError` where
    no start lowers the potential."""
    v = mode_step(frame, spec.mode)
    E0 = frame.energy(x, lam)[0]
    best = None
    for s in (1e-3, 1e-2, 0.1, 0.3):
        for sign in (1.0, -1.0):
            try:
                E = frame.energy(x + sign * s * v, lam)[0]
            except FemnetError:
                continue
            if E < E0 - 1e-14 * abs(E0) and (best is None or E < best[0] - 1e-12 * abs(best[0])):
                best = (E, sign * s, sign)
    if best is None:
        raise FemnetError(f"no step along the critical mode at load factor {lam:.6g} lowers the potential")
    y, st = minimise(x + best[1] * v)
    return y, st, best[2]
