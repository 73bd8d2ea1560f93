r"""femnet's Newton against the energy minimisers of the field, on the same shear energy.

For a few steps of the stiffening curve of one periodic network
(:func:`femnet.nonlinear.shear.shear_frame`), every method minimises the same
corotational potential ``Pi(x) = Frame.energy(x, gamma)`` with gradient
``R(x) = Frame.residual(x, gamma)``, starts from the same state (the converged
state of the previous step of the Newton curve, no predictor) and stops at
the same test, femnet Newton's relative residual ``||R|| / ||F|| <= tol``
(``F = Frame.force_scale``, :mod:`femnet.nonlinear.newton`):

* ``newton``: :func:`~femnet.nonlinear.path.solve_path` with
  :data:`~femnet.nonlinear.shear.SHEAR_OPTIONS` (which also asks its energy
  increment test);
* ``lbfgs``: ``scipy.optimize.minimize(method="L-BFGS-B", jac=True)``, memory
  :data:`LBFGS_MEMORY`, scipy's own stopping tests switched off (``ftol = gtol
  = 0``): stopped by the callback at ``tol``, or by scipy when its line search
  can make no progress (its message is kept);
* ``fire``: :func:`fire`, the FIRE minimiser of Bitzek et al., Phys. Rev.
  Lett. 97, 170201 (2006), with their standard parameters.

CPU time (process time, on which the caps act: on a shared machine wall
time depends on the other load) and wall time, iterations, gradient
evaluations (calls of ``Frame.residual``, Newton's line searches included)
and the final relative residual are reported, and the minimum reached is compared with Newton's from the same
start: ``dPi = (Pi - Pi_newton) / Pi_newton`` and ``dx = ||x - x_newton|| /
||x_newton||``.  Each minimiser is capped at ``max_iter`` iterations and
``max_seconds``; a capped run is reported as not converged, never dropped.
"""

import time

import numpy as np

#: L-BFGS memory (scipy's default)
LBFGS_MEMORY = 10
#: FIRE parameters of Bitzek et al. (2006): N_min, f_inc, f_dec, alpha_start, f_alpha
FIRE_PARAMS = dict(n_min=5, f_inc=1.1, f_dec=0.5, alpha_start=0.1, f_alpha=0.99)
#: the benchmark network (issue 19): 3766 dofs, Newton takes about a second per curve
NETWORK = dict(L_over_lc=15.0, box=2.5, seed=1, lam=0.191)
#: its strain grid: ``strain_steps(0.3, 12, "log", 1e-3)``; the steps compared
GRID = dict(strain_max=0.3, steps=12, spacing="log", log_from=1e-3)
STEPS = (1, 6, 9, 12)
#: relative residuals at which the time to reach them is reported
MILESTONES = (1e-2, 1e-4, 1e-6)


class Objective:
    """``Pi`` and ``R`` of a :class:`~femnet.nonlinear.corotational.Frame` at
    load factor ``lam``, with the relative residual of every evaluation.

    ``n_eval`` counts gradient evaluations; ``rel`` and ``x`` are those of the
    last one; ``reached[t]`` the CPU seconds (since construction) at which the
    relative residual first fell to each of :data:`MILESTONES`.
    """

    def __init__(self, frame, lam):
        self.frame, self.lam = frame, float(lam)
        self.n_eval = 0
        self.x, self.rel = None, np.inf
        self.t0, self.reached = time.process_time(), {}

    def __call__(self, x):
        """``(Pi(x), R(x))``."""
        E, st = self.frame.energy(x, self.lam)
        R, _ = self.frame.residual(x, self.lam, st)
        scale = np.linalg.norm(self.frame.force_scale(st, self.lam))
        self.n_eval += 1
        self.x, self.rel = x.copy(), float(np.linalg.norm(R) / scale) if scale > 0 else 0.0
        for t in MILESTONES:
            if self.rel <= t and t not in self.reached:
                self.reached[t] = time.process_time() - self.t0
        return E, R

    def relative_residual(self, x):
        """``||R|| / ||F||`` at ``x`` (the last evaluation's when ``x`` is its point)."""
        if self.x is None or not np.array_equal(x, self.x):
            self(x)
        return self.rel


def fire(objective, x0, tol, dt_max, max_iter=100_000, max_seconds=np.inf, **params):
    """Minimise with FIRE (Bitzek et al. 2006) until ``objective.rel <= tol``.

    Unit masses; per iteration one gradient evaluation: the power ``P = F.v``
    (``F = -R``) decides; for ``P > 0`` the velocity is mixed towards the
    force, ``v = (1 - alpha) v + alpha |v| F/|F|``, and after more than
    ``n_min`` such steps ``dt = min(f_inc dt, dt_max)``, ``alpha = f_alpha
    alpha``; for ``P <= 0`` ``v = 0``, ``dt = f_dec dt``, ``alpha =
    alpha_start``; then the semi-implicit Euler step ``v += dt F``, ``x += dt
    v``.  Starts at ``dt = dt_max / 10`` (their ``dt_max ~ 10 dt_MD``).
    ``params`` override :data:`FIRE_PARAMS`.

    Returns ``(x, iterations, converged)``.
    """
    p = {**FIRE_PARAMS, **params}
    t0 = time.process_time()
    x = np.array(x0, dtype=float)
    v = np.zeros_like(x)
    dt, alpha, n_pos = 0.1 * dt_max, p["alpha_start"], 0
    _, R = objective(x)
    for it in range(max_iter):
        if objective.rel <= tol:
            return x, it, True
        if time.process_time() - t0 > max_seconds:
            break
        F = -R
        P = float(F @ v)
        if P > 0:
            v = (1.0 - alpha) * v + alpha * (np.linalg.norm(v) / np.linalg.norm(F)) * F
            if n_pos > p["n_min"]:
                dt, alpha = min(dt * p["f_inc"], dt_max), alpha * p["f_alpha"]
            n_pos += 1
        else:
            v[:] = 0.0
            dt, alpha, n_pos = dt * p["f_dec"], p["alpha_start"], 0
        v += dt * F
        x += dt * v
        _, R = objective(x)
    else:
        it = max_iter
    return x, it, objective.rel <= tol


def lbfgs(objective, x0, tol, max_iter=50_000, max_seconds=np.inf):
    """Minimise with scipy's L-BFGS-B until ``objective.rel <= tol`` (checked at
    every accepted iterate).  Returns ``(x, iterations, converged, scipy message)``."""
    from scipy.optimize import minimize

    t0 = time.process_time()
    count = [0]

    def stop(intermediate_result):
        count[0] += 1
        if (objective.relative_residual(intermediate_result.x) <= tol
                or time.process_time() - t0 > max_seconds):
            raise StopIteration

    res = minimize(objective, np.array(x0, dtype=float), jac=True, method="L-BFGS-B", callback=stop,
                   options=dict(maxiter=max_iter, maxfun=20 * max_iter, maxcor=LBFGS_MEMORY,
                                ftol=0.0, gtol=0.0))
    rel = objective.relative_residual(res.x)
    return res.x, count[0], rel <= tol, str(res.message)


def largest_stiffness(frame, x, lam):
    """Largest eigenvalue of the tangent at ``(x, lam)`` (sets FIRE's time step),
    to 1e-3 relative."""
    from scipy.sparse.linalg import eigsh
    K = frame.tangent(frame.state(x, lam)).csr()
    # a fixed start vector: ARPACK's default is random, and FIRE's path depends on dt_max
    return float(eigsh(K, k=1, which="LA", tol=1e-3, v0=np.ones(K.shape[0]),
                       return_eigenvectors=False)[0])


class _Counted:
    """A frame whose ``residual`` calls are counted (Newton's gradient evaluations)."""

    def __init__(self, frame):
        self._frame, self.n_eval = frame, 0

    def __getattr__(self, name):
        return getattr(self._frame, name)

    def residual(self, *a, **kw):
        self.n_eval += 1
        return self._frame.residual(*a, **kw)


def compare_step(frame, x_prev, gamma, methods=("newton", "lbfgs", "fire"), max_iter=None,
                 max_seconds=120.0):
    """Rows (one per method) for the step from the converged ``x_prev`` to ``gamma``.

    ``max_iter`` (default: L-BFGS 50000, FIRE 200000) and ``max_seconds`` cap
    the two minimisers (CPU seconds).  Row keys: ``gamma, method, cpu_s, wall_s, iterations,
    gradient_evals, rel_residual, converged, dPi, dx, time_over_newton``, the
    seconds to reach each of :data:`MILESTONES` (``s_to_1e-02``, ...: NaN if
    never; not measured for Newton) and a ``note``.  BLAS runs single-threaded
    (:class:`~femnet.ensemble.runner.single_threaded_blas`), for every method.
    """
    from femnet.runs.runner import single_threaded_blas

    with single_threaded_blas():
        return _compare(frame, x_prev, gamma, methods, max_iter, max_seconds)


def _compare(frame, x_prev, gamma, methods, max_iter, max_seconds):
    from femnet.nonlinear.path import solve_path
    from femnet.nonlinear.shear import SHEAR_OPTIONS

    tol = SHEAR_OPTIONS.tol_force
    counted = _Counted(frame)
    t0, w0 = time.process_time(), time.perf_counter()
    res = solve_path(counted, [gamma], SHEAR_OPTIONS, x0=x_prev)
    t_newton, w_newton = time.process_time() - t0, time.perf_counter() - w0
    x_ref = res.x
    E_ref, _ = frame.energy(x_ref, gamma)
    rows = []

    def row(method, x, seconds, wall, iterations, n_eval, converged, reached, note):
        E, _ = frame.energy(x, gamma)
        rows.append(dict(gamma=float(gamma), method=method, cpu_s=seconds, wall_s=wall,
                         iterations=int(iterations),
                         gradient_evals=int(n_eval),
                         rel_residual=Objective(frame, gamma).relative_residual(x),
                         converged=bool(converged), dPi=(E - E_ref) / abs(E_ref),
                         dx=float(np.linalg.norm(x - x_ref) / np.linalg.norm(x_ref)),
                         time_over_newton=seconds / t_newton,
                         **{f"s_to_{t:.0e}": reached.get(t, np.nan) for t in MILESTONES}, note=note))

    for m in methods:
        if m == "newton":
            row("newton", x_ref, t_newton, w_newton, res.path["path_iterations"][0], counted.n_eval,
                res.path["path_residual"][0] <= tol or res.path["path_at_floor"][0], {},
                f"{res.factorizations} factorizations, {res.path['path_substeps'][0]} substeps")
            continue
        obj = Objective(frame, gamma)
        t0, w0 = time.process_time(), time.perf_counter()
        if m == "lbfgs":
            x, its, ok, msg = lbfgs(obj, x_prev, tol, max_iter or 50_000, max_seconds)
            note = "" if ok else f"scipy: {msg}"
        elif m == "fire":
            dt_max = 1.0 / np.sqrt(largest_stiffness(frame, x_prev, gamma))
            x, its, ok = fire(obj, x_prev, tol, dt_max, max_iter or 200_000, max_seconds)
            note = f"dt_max = {dt_max:.3g}"
        else:
            raise ValueError(f"methods: unknown method {m!r} (newton, lbfgs, fire)")
        seconds, wall = time.process_time() - t0, time.perf_counter() - w0
        if not ok:
            note = f"did not reach tolerance in {its} iterations / {seconds:.3g} s CPU; {note}"
        row(m, x, seconds, wall, its, obj.n_eval, ok, obj.reached, note)
    return rows


def cantilever(n=8, mu=1e3, a=3.0):
    """A small frame on which every minimiser converges: a clamped elastica of
    ``n`` elements (``L = kappa = 1``, stretching modulus ``mu``) under a dead
    transverse end load ``a`` at load factor 1 (tip rotation ~0.6 rad at a = 3)."""
    from femnet.nonlinear.corotational import Frame
    nd = np.full((n + 1, 3), -1)
    nd[1:] = np.arange(3 * n).reshape(n, 3)
    f = np.zeros(3 * n)
    f[nd[-1, 1]] = a
    return Frame(np.tile([1.0 / n, 0.0], (n, 1)), np.column_stack([nd[:-1], nd[1:]]), mu, 1.0, 3 * n, f=f)


def minimisers(steps=STEPS, max_seconds=120.0, max_iter=None, network=None, grid=None):
    """The comparison on :data:`NETWORK` along :data:`GRID` at the steps ``steps``
    (1-based indices into the strain grid): a list of rows (:func:`compare_step`)."""
    from femnet.bulk.ensemble import BULK_MIN_SEGMENT
    from femnet.network.periodic import make_periodic_network
    from femnet.nonlinear.path import solve_path
    from femnet.nonlinear.shear import SHEAR_OPTIONS, shear_frame, strain_steps

    net_p = {**NETWORK, **(network or {})}
    g = {**GRID, **(grid or {})}
    strains = strain_steps(g["strain_max"], g["steps"], g["spacing"], g["log_from"])
    box = [float(net_p["box"])] * 2
    net = make_periodic_network(net_p["L_over_lc"], box, net_p["seed"], lam=net_p["lam"],
                                min_segment=BULK_MIN_SEGMENT)
    frame, _ = shear_frame(net)
    xs = [np.zeros(frame.n_dof)]
    solve_path(frame, strains[1:], SHEAR_OPTIONS, callback=lambda k, x, *a: xs.append(x.copy()))
    rows = []
    for k in steps:
        for r in compare_step(frame, xs[k - 1], strains[k], max_iter=max_iter, max_seconds=max_seconds):
            rows.append(dict(step=int(k), n_dof=frame.n_dof, **r))
    return rows
