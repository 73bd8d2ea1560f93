"""The disc ensemble: its parameters, networks and per-network accumulators, run by the one runner.

Network ``i`` of a run with master seed ``s`` is the disc network of
``numpy.random.SeedSequence(s, spawn_key=(i,))``; :func:`network_result` bins
its responses (:func:`~femnet.ensemble.grid.bin_response`) and
:func:`run_ensemble` runs it into a :class:`~femnet.ensemble.store.Store`
through :func:`femnet.runs.runner.run_ensemble`.
"""

from femnet.errors import FemnetError
from femnet.ensemble.grid import LOADS, Grid, bin_response
from femnet.ensemble.store import DEFAULT_BATCHES, Store
from femnet.runs import runner
from femnet.runs.runner import network_seed, refused_as
from femnet.solvers.base import DEFAULT_SOLVER


def make_params(L_over_lc, R, seed, lam=None, l_b=None, L=1.0, mu=1.0, min_segment=None,
                nr=20, nt=64, nc=24, n_batches=DEFAULT_BATCHES, solver=DEFAULT_SOLVER[0]):
    """The parameter dict of an ensemble (the keys of :data:`~femnet.ensemble.store.PARAM_KEYS`).

    Exactly one of ``lam`` and ``l_b``.  Grid entries may be None to mean
    "whatever the existing file has" (or the default for a new file).
    """
    from femnet.network.disc import MIN_SEGMENT, check_positive
    if (lam is None) == (l_b is None):
        raise FemnetError("give exactly one of lambda and l_b")
    check_positive(L_over_lc=L_over_lc, R=R, L=L, mu=mu, l_b=l_b, lam=lam)
    seed = int(seed)
    if not 0 <= seed < 2 ** 63:
        raise FemnetError(f"seed must be an integer in [0, 2^63) (got {seed})")
    for name, v, lo in (("radial bins", nr, 1), ("angular bins", nt, 4),
                        ("Cartesian bins", nc, 1), ("batches", n_batches, 2)):
        if v is not None and int(v) < lo:
            raise FemnetError(f"number of {name} must be at least {lo} (got {v})")
    ms = MIN_SEGMENT if min_segment is None else float(min_segment)
    if ms < 0:
        raise FemnetError(f"min_segment must be >= 0 (got {ms})")
    return dict(L_over_lc=float(L_over_lc), L=float(L), mu=float(mu), R=float(R),
                stiffness_kind="lam" if lam is not None else "l_b",
                stiffness_value=float(lam if lam is not None else l_b),
                min_segment=ms, seed=seed,
                n_batches=None if n_batches is None else int(n_batches),
                nr=None if nr is None else int(nr), nt=None if nt is None else int(nt),
                nc=None if nc is None else int(nc), solver=str(solver))


def make_network(params, i):
    """Network ``i`` of an ensemble (deterministic in ``params`` and ``i``)."""
    from femnet.network import make_disc_network
    return make_disc_network(
        params["L_over_lc"], R=params["R"], seed=network_seed(params["seed"], i),
        L=params["L"], mu=params["mu"], min_segment=params["min_segment"],
        **{params["stiffness_kind"]: params["stiffness_value"]})


def solve_network(params, net):
    from femnet.frame.response import solve
    return solve(net, list(LOADS), solver=(params["solver"], {}))


def network_result(params, i, grid=None):
    """Accumulators of disc network ``i`` or the reason it is excluded (str)."""
    grid = grid or Grid.of(params)
    try:
        net = make_network(params, i)
    except FemnetError:
        return "generation"
    return refused_as(lambda: bin_response(net, solve_network(params, net), grid))


def run_ensemble(path, n, params, **kw):
    """Run (or resume, or extend) a disc ensemble of ``n`` networks into ``path``
    (:func:`femnet.runs.runner.run_ensemble` of :func:`network_result` into a
    :class:`~femnet.ensemble.store.Store`; ``params`` of :func:`make_params`,
    ``kw`` its runner options)."""
    return runner.run_ensemble(path, n, params, result=network_result, store_type=Store, **kw)
