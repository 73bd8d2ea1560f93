r"""The one factorized solve: a compiled model's stiffness factored once, every load case solved on it.

>>> from femnet.frame.response import compile_model
>>> fz = factorize(compile_model(net), solver=("cholmod", {}))    # doctest: +SKIP
>>> X, info = fz.solve_columns(B)                                  # doctest: +SKIP
>>> sols = fz.solve([("monopole", {}), ("dipole", {})])           # doctest: +SKIP

:func:`factorize` is the one place where a pipeline builds a solver
(:func:`~femnet.solvers.base.make_solver`) for a model: it sets the solver
policy (``amg`` and PETSc's ``gamg`` get the model's rigid-body modes as
near-null space, ``auto`` the number of columns, those modes as a function
and no AMG-CG attempt where every joint is a ball joint), and with
``regularize`` the fallback for exact zero modes (``K + REG_EPS diag(K)``,
refined against ``K``: rigid sub-clusters hinged to the rest at one
crosslink, :func:`solve_regularized`).  The :class:`Factorization` solves
plain columns (:meth:`~Factorization.solve_columns`) or load cases to
:class:`~femnet.frame.solution.Solution` objects
(:meth:`~Factorization.solve`) and checks them column by column: the
solver's certified residual and the energy balance
(:func:`energy_balance`, :data:`ENERGY_TOL`), whose element energies come
from one chunked pass over the columns
(:func:`~femnet.frame.energy.column_energies`).
"""

import numpy as np
import scipy.sparse as sp

from femnet.errors import FloppyNetworkError, IllConditionedError
from femnet.frame.dofs import HINGED
from femnet.frame.elements import TERMS
from femnet.frame.energy import column_energies, imposed_arrays, spring_energies, term_energies
from femnet.frame.loads import make_load
from femnet.frame.nullspace import network_rigid_body_modes
from femnet.frame.solution import solution
from femnet.solvers.auto import resolve
from femnet.solvers.base import DEFAULT_SOLVER, TOL, SolveInfo, make_solver, residuals
from femnet.solvers.direct import DirectSolver
from femnet.timing import stage

#: relative tolerance of the energy-balance check (every linear solve)
ENERGY_TOL = 1e-8
#: relative regularisation of the fallback for exact zero modes
REG_EPS = 1e-12
#: the solvers that factor (the regularised fallback needs a factor)
FACTORS = ("cholmod", "cholespy", "superlu", "petsc")
#: a plain factor: no floppy probe, no certificate, no refinement (the caller checks)
PLAIN = dict(check_floppy=False, tol=np.inf, max_refine=0)


def all_hinged(model, dofs):
    """True when no crosslink of ``model`` transmits a moment (no welded node,
    no spring of nonzero ``k_theta``)."""
    welded = np.any(np.asarray(model.joint)[model.segments] != HINGED)
    springs = dofs.n_springs and np.any(dofs.spring_k != 0)
    return not (welded or springs)


def solver_spec(model, solver=DEFAULT_SOLVER, columns=1):
    """``(name, options)`` of ``solver`` for the compiled ``model`` and
    ``columns`` right-hand sides: the solver policy of every pipeline (module
    docstring); other solvers are returned as they are."""
    name, opts = (solver, {}) if isinstance(solver, str) else solver
    geo, dofs = model.geometry, model.dofs
    if (name == "amg" or (name == "petsc" and opts.get("method") == "gamg")) and "B" not in opts:
        opts = dict(opts, B=network_rigid_body_modes(geo, dofs))
    elif name == "auto":        # no AMG-CG attempt on ball-jointed networks (rods: it stalls)
        opts = {"columns": columns, "B": lambda: network_rigid_body_modes(geo, dofs),
                "iterative": not all_hinged(geo, dofs), **opts}
    return name, opts


def build_solver(K, solver):
    """The solver ``solver`` (``(name, options)``) of the matrix ``K``: the one
    call of the solver factory of the pipelines."""
    return make_solver(K, solver)


def shifted_factor(K, shift, solver=("cholmod", {})):
    """A plain factor (no probe, no certificate) of ``K + diag(shift)``, ``K`` an
    element system, in the fill-reducing order of ``K``'s own factor: for the
    regularised fallback, the mechanism search of a singular stiffness and
    the diagnosis of a floppy one."""
    name, opts = (solver, {}) if isinstance(solver, str) else solver
    Kr = K.csr() + sp.diags(shift)
    Kr.coords = getattr(K, "coords", None)
    return build_solver(Kr, (name, dict(opts, **PLAIN)))


def solve_regularized(K, B, solver, factor=None):
    """Solve ``K X = B``, falling back to a regularised solve + refinement on zero modes.

    Returns ``(X, largest scaled residual, "ok" | "regularized")``; the
    regularised path (``K + REG_EPS diag(K)``, refined against ``K``) handles the
    exact zero modes of rigid sub-clusters hinged at one crosslink.
    ``factor``: a solver already built on ``K`` (used instead of ``solver``'s).
    """
    try:
        X, info = (build_solver(K, solver) if factor is None else factor).solve(B)
        return X, float(np.max(info.residual, initial=0)), "ok"
    except (FloppyNetworkError, IllConditionedError) as exc:
        # zero mode, or refinement budget exhausted: regularise and refine longer (the message
        # alone is kept: the exception's traceback would keep the first factor alive)
        first = str(exc)
    X, res = _regularized(K, B, solver, first)
    return X, float(np.max(res)), "regularized"


def _regularized(K, B, solver, first):
    """``(X, residuals)`` of ``K X = B`` by the factor of ``K + REG_EPS diag(K)``
    refined against ``K`` to :data:`~femnet.solvers.base.TOL` (scaled 2-norm);
    ``first`` the message of the solve that failed."""
    d = 1.0 / np.sqrt(np.maximum(K.diagonal(), 1e-300))
    name, opts = (solver, {}) if isinstance(solver, str) else solver
    if name == "auto":          # the factor, unless it does not fit (AMG-CG, if tried, did not certify)
        choice, opts, amg = resolve(K, opts)
        if choice == "amg":     # AMG-CG alone, and it stopped: a stall, which no shift cures
            raise IllConditionedError(first) from None
        name = "cholmod"
    if name not in FACTORS:
        name, opts = "cholmod", {}
    try:
        s = shifted_factor(K, REG_EPS * K.diagonal(), (name, opts))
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
    return X, res


def imposed_columns(cases, width):
    """``(elems (p,), cols (p,), d0 (p, width))``: the imposed end displacements
    of the load cases ``cases``, column ``j`` those of ``cases[j]``."""
    parts = [imposed_arrays(c.imposed, width) for c in cases]
    elems = np.concatenate([p[0] for p in parts]) if parts else np.zeros(0, np.int64)
    cols = np.concatenate([np.full(len(p[0]), j, np.int64) for j, p in enumerate(parts)]) \
        if parts else np.zeros(0, np.int64)
    d0 = np.concatenate([p[1] for p in parts]) if parts else np.zeros((0, width))
    return elems, cols, d0


def energy_balance(system, B, X, imposed=None):
    r"""``(work (k,), scale (k,))`` of the columns of ``X`` (n_dof, k) solved for
    ``B``, with ``imposed`` ``(elems, cols, d0)`` end displacements (or None).

    With nodal loads ``f`` and imposed end displacements ``d0`` (supports,
    periodic strain, a dipole) the energy is ``E = 1/2 x.f + 1/2 sum_e
    d0_e . K_e d_e``, ``d_e = P_e x + d0_e``; ``f = b + P^T K d0`` is
    recovered from the right-hand side ``b``.  A dipole's two terms nearly
    cancel on soft networks, so the rounding error is measured against
    ``|w1| + |w2|`` and the unrelaxed energy ``1/2 d0.K d0``, whichever is
    larger (:func:`check_energy` adds ``|E|``).
    """
    k = X.shape[1]
    w1 = 0.5 * np.einsum("ik,ik->k", B, X)
    w2, unrelaxed = np.zeros(k), np.zeros(k)
    if imposed is not None and len(imposed[0]):
        elems, cols, d0 = imposed
        p = system.k[elems] * np.einsum("eri,ei->er", system.F[elems], d0)
        kd0 = np.einsum("eri,er->ei", system.F[elems], p)                    # K_e d0_e
        e = system.edofs[elems]
        px = np.where(e >= 0, X[np.maximum(e, 0), cols[:, None]], 0.0)       # P_e x of its column
        w1 += 0.5 * np.bincount(cols, np.sum(kd0 * px, axis=1), minlength=k)
        w2 = 0.5 * np.bincount(cols, np.sum(kd0 * (px + d0), axis=1), minlength=k)
        unrelaxed = 0.5 * np.bincount(cols, np.sum(kd0 * d0, axis=1), minlength=k)
    return w1 + w2, np.maximum(np.abs(w1) + np.abs(w2), unrelaxed)


def check_energy(energy, work, scale, names=None):
    """Raise :class:`~femnet.errors.IllConditionedError` for the first column
    whose ``energy`` (k,) differs from its ``work`` (k,) by more than
    :data:`ENERGY_TOL` of ``max(scale, |energy|)`` (:func:`energy_balance`);
    ``names`` (k,) name the load cases in the message."""
    energy, work = np.asarray(energy, float), np.asarray(work, float)
    size = np.maximum(np.maximum(scale, np.abs(energy)), 1e-300)
    bad = ~(np.abs(energy - work) <= ENERGY_TOL * size)
    if bad.any():
        j = int(np.argmax(bad))
        what = names[j] if names is not None else f"column {j}"
        raise IllConditionedError(f"energy balance violated for {what}: E = {energy[j]:.6e}, "
                                  f"work {work[j]:.6e}")


class Factorization:
    """The stiffness of the compiled ``model`` factored once (built by :func:`factorize`).

    ``model`` the :class:`~femnet.frame.response.FrameModel`, ``solver`` the
    ``(name, options)`` used (:func:`solver_spec`), ``factor`` the solver
    (None once a regularised solve replaced it), ``status`` ``ok`` or
    ``regularized`` (a solve needed the fallback: the model has exact zero
    modes that the loads do not excite).
    """

    def __init__(self, model, solver=DEFAULT_SOLVER, columns=1, regularize=False, factor=None):
        self.model, self.regularize = model, regularize
        self.solver = solver_spec(model, solver, columns)
        self.status, self._first, self._shifted = "ok", None, None
        self.factor = factor
        if factor is None:
            try:
                self.factor = build_solver(model.system, self.solver)
            except (FloppyNetworkError, IllConditionedError) as exc:
                if not regularize:
                    raise
                self._first = str(exc)

    @property
    def dofs(self):
        return self.model.dofs

    @property
    def system(self):
        return self.model.system

    def solve_columns(self, B, regularize=None, product=None):
        """``(X, SolveInfo)`` of ``K X = B`` (``B`` (n_dof,) or (n_dof, k)), every
        column certified by the solver; with ``regularize`` (None: the
        factorization's own), the fallback of :func:`solve_regularized` where
        the factor or its solve fails; ``product``: the residual product of a
        direct factor (:meth:`~femnet.solvers.direct.DirectSolver.solve`)."""
        regularize = self.regularize if regularize is None else regularize
        if self.factor is not None:
            try:
                return self.factor.solve(B) if product is None else self.factor.solve(B, product)
            except (FloppyNetworkError, IllConditionedError) as exc:
                if not regularize:
                    raise
                self._first = str(exc)
            self.factor = None               # freed before the regularised factor is built
        K = self.system
        B2 = np.asarray(B, float).reshape(K.shape[0], -1)
        X, res = _regularized(K, B2, self.solver, self._first)
        self.status = "regularized"
        info = SolveInfo("regularized", res, np.zeros(len(res), np.int64))
        return (X[:, 0] if np.ndim(B) == 1 else X), info

    def solve_energies(self, B, imposed=None):
        """``(X, SolveInfo, energies)``: :meth:`solve_columns` of ``B`` (n_dof, k)
        and the :meth:`energies` of its columns (``imposed`` ``(elems, cols, d0)``).

        With a direct factor they are taken from the element projections
        ``F x_e`` of the residual products that certify each column (the
        solver's last product of a column is of its final value,
        :meth:`~femnet.solvers.direct.DirectSolver.solve`), so the energies
        need no pass over the elements of their own; the imposed ends are
        then evaluated from their views ``P x + d0``."""
        system, dofs = self.system, self.dofs
        if not isinstance(self.factor, DirectSolver):
            X, info = self.solve_columns(B)
            return X, info, self.energies(X, imposed)
        nb, k = len(system.edofs) - dofs.n_springs, B.shape[1]
        terms = TERMS[dofs.dim]
        out = {kind: np.zeros((nb, k)) for kind in ("stretch", "bend", "twist")}

        def product(Xt, cols):
            every = len(cols) == k                     # the first pass: no column scatter

            def visit(sl, p):
                hi = min(sl.stop, nb)
                if hi > sl.start:
                    q = p[:hi - sl.start] ** 2
                    q *= 0.5 * system.k[sl.start:hi, :, None]
                    for kind, ts in terms.items():
                        if ts.stop > ts.start:         # (no twist in 2D)
                            e = q[:, ts].sum(axis=1)
                            if every:
                                out[kind][sl.start:hi] = e
                            else:
                                out[kind][sl.start:hi, cols] = e
            return system.product(Xt, visit)
        X, info = self.solve_columns(B, product=product)
        if self.factor is None:                         # regularised: the energies afresh
            return X, info, self.energies(X, imposed)
        if imposed is not None and len(imposed[0]):
            self._imposed_energies(out, X, imposed)
        m = self.model.geometry.n_segments
        if nb != m:
            out = {kind: e[:m] + e[m:] for kind, e in out.items()}
        return X, info, self._with_springs(out, X)

    def _imposed_energies(self, out, X, imposed):
        """Overwrite in ``out`` the energies of the elements with imposed end
        displacements, from their views ``P x + d0`` (as :func:`~femnet.frame.energy.column_energies`)."""
        elems, cols, d0 = imposed
        pairs, inv = np.unique(np.column_stack([elems, cols]), axis=0, return_inverse=True)
        e, c = pairs[:, 0], pairs[:, 1]
        ed = self.system.edofs[e]
        D = np.where(ed >= 0, X[np.maximum(ed, 0), c[:, None]], 0.0)
        np.add.at(D, inv.ravel(), d0)
        for kind, v in term_energies(self.system.F[e], self.system.k[e], D).items():
            out[kind][e, c] = v

    def _with_springs(self, out, X):
        out["spring"] = spring_energies(self.dofs, X)
        out["total"] = sum(out[key].sum(axis=0) for key in ("stretch", "bend", "twist", "spring"))
        return out

    def energies(self, X, imposed=None):
        """Energies of every column of ``X`` (n_dof, k): a dict of ``stretch``,
        ``bend``, ``twist`` (m, k) per segment (:func:`~femnet.frame.energy.column_energies`;
        ``imposed`` ``(elems, cols, d0)``), ``spring`` (p, k) per spring pair and
        ``total`` (k,)."""
        m = self.model.geometry.n_segments
        return self._with_springs(column_energies(self.system, X, imposed, m, self.dofs.n_springs), X)

    def check_energy(self, B, X, energy, imposed=None, names=None):
        """The energy balance of every column (:func:`energy_balance`, :func:`check_energy`)."""
        work, scale = energy_balance(self.system, B, X, imposed)
        check_energy(energy, work, scale, names)

    def solve(self, loads, energies=True, members=False):
        """One :class:`~femnet.frame.solution.Solution` per load case of ``loads``
        (:class:`~femnet.frame.loads.LoadCase` objects or, for networks,
        ``(name, options)`` specs), all solved as the columns of one solve.

        ``energies``: per-segment energies and the energy balance checked;
        ``members``: member forces, rotations and reactions too (what a
        solution file holds).
        """
        geo, dofs, system = self.model.geometry, self.dofs, self.system
        with stage("assemble"):
            cases = [make_load(geo, dofs, spec, system) for spec in loads]
            B = np.empty((dofs.n_dof, len(cases)), order="F")
            for j, case in enumerate(cases):            # one copy of the loads: rhs become B's columns
                B[:, j] = case.rhs
                case.rhs = B[:, j]
        with stage("solve"):
            if energies and not members:
                X, info, energies = self.solve_energies(
                    B, imposed_columns(cases, system.edofs.shape[1]))
            else:
                X, info = self.solve_columns(B)
        with stage("energy"):
            return self.solutions(cases, X, info, energies, members)

    def solutions(self, cases, X, info, energies=True, members=False):
        """The :class:`~femnet.frame.solution.Solution` of each load case
        ``cases[j]`` from the column ``X[:, j]`` (``X`` (n_dof, k) or, for one
        case, (n_dof,)), checked as :meth:`solve` checks them; ``energies``
        True, False or the :meth:`energies` of ``X`` where computed already."""
        X = X.reshape(self.dofs.n_dof, -1)
        sols = [solution(self.model, case, X[:, j], info, members=members)
                for j, case in enumerate(cases)]
        if members or energies is not False:
            imposed = imposed_columns(cases, self.system.edofs.shape[1])
            if not members:
                e = energies if isinstance(energies, dict) else self.energies(X, imposed)
                for j, sol in enumerate(sols):
                    sol.stretch_energy, sol.bend_energy = e["stretch"][:, j], e["bend"][:, j]
                    sol.twist_energy = e["twist"][:, j] if self.dofs.dim == 3 else None
                    sol.spring_energy = e["spring"][:, j]
            B = np.column_stack([case.rhs for case in cases])
            self.check_energy(B, X, [sol.energy for sol in sols], imposed, [c.name for c in cases])
        return sols


def factorize(model, solver=DEFAULT_SOLVER, columns=1, regularize=False, factor=None):
    """The :class:`Factorization` of the compiled ``model`` (a
    :class:`~femnet.frame.response.FrameModel`) by ``solver`` (a name or
    ``(name, options)`` of :func:`~femnet.solvers.base.make_solver`, with
    the policy of :func:`solver_spec` for ``columns`` right-hand sides);
    ``regularize``: fall back to the regularised solve on exact zero modes;
    ``factor``: a solver already built on ``model.system`` (used as it is)."""
    return Factorization(model, solver, columns, regularize, factor)
