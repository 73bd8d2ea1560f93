r"""One network of an active-load study: its loads, one factorization, its measures.

Network ``i`` of a run with master seed ``s``: a disc
(:func:`~femnet.network.make_disc_network` with
``numpy.random.SeedSequence(s, spawn_key=(i,))``, the networks of ``femnet
ensemble``) or a periodic box (:func:`~femnet.network.periodic.make_periodic_network`
with seed ``s + i``, those of ``femnet bulk`` and ``femnet greens``).  Load
kind ``k`` (:data:`~femnet.problem.active.KINDS`) is placed by
:func:`~femnet.problem.active.place_load` with the generator
``SeedSequence(s, spawn_key=(i, 1, KINDS.index(k)))``: its own stream, so the
placement of one kind does not depend on which others run.  Loads are
centred within ``place_radius`` of the disc's centre (anywhere in a box).

Every kind is solved contractile (``F > 0``) and extensile (``F < 0``) with
the three unit boundary strains ``e = xx, yy, xy`` (a disc's wall moved by
``e x``, or the box strain ``e``) as further columns of the same
factorization (:func:`~femnet.problem.linear.solve_variants`); the strained
columns give each network's Betti and virial residuals
(:mod:`femnet.analysis.active`).

Force levels ``F`` are in units of the buckling scale ``kappa / l_c^2``
(``l_c = L / (L/l_c)`` requested).  This is the linear regime: every level is
the unit solution scaled by ``F`` (``P``, ``D`` by ``F``, the energy by
``F^2``, the Euler factor by ``1 / F``; the ratios unchanged), and a level
above :data:`LINEAR_FORCE_MAX` is refused (:func:`check_levels`): the
nonlinear path, which will follow the pairs as they move, is not built yet.
"""

import time

import numpy as np

from femnet.errors import FemnetError, arg
from femnet.problem.active import KINDS

#: the signs of the loads: contractile F > 0, extensile F < 0
SIGNS = ("contractile", "extensile")
#: largest force level of the linear regime, in units of kappa / l_c^2 (docs/active.md: over
#: 15000 loads of the five kinds at lambda/L 0.089-0.412, linear theory puts the most compressed
#: segment at its Euler load at F >= 0.013, and >= 0.034 in 99 % of them: at this level every
#: segment stays below 8 % of its Euler load, and below 3 % in 99 % of the loads)
LINEAR_FORCE_MAX = 1e-3
#: per-network scalars
SCALARS = ("n_nodes", "n_segments", "l_c", "virial_error", "betti_error", "seconds")
#: per-network, per-kind placement: the pair's nodes (-1 for cells and inclusions), centre,
#: size (pair length, cell or inclusion radius), nodes loaded
PLACEMENT = ("node_i", "node_j", "centre_x", "centre_y", "size", "n_loaded")
#: default placement and fit lengths, in units of L (None: derived, see make_active_params)
DEFAULTS = dict(place_radius=0.25, span=2, pair_length=None, cell_pairs=6, cell_radius=0.1,
                inclusion_radius=0.15, window=None)


def check_levels(levels):
    """The force levels as floats, each positive and at most :data:`LINEAR_FORCE_MAX`
    (in ``kappa / l_c^2``)."""
    levels = [float(v) for v in np.ravel(levels)]
    if not levels or not all(np.isfinite(v) and v > 0 for v in levels):
        raise FemnetError(f"{arg('levels')}: expected positive force levels, got {levels}")
    big = [v for v in levels if v > LINEAR_FORCE_MAX]
    if big:
        raise FemnetError(f"{arg('levels')}: {big[0]:g} kappa/l_c^2 is beyond the linear regime "
                          f"(at most {LINEAR_FORCE_MAX:g}): the nonlinear path is not built yet")
    return levels


def make_active_params(L_over_lc, seed, R=None, box=None, lam=None, l_b=None, L=1.0, mu=1.0,
                       min_segment=None, kinds=KINDS[:4], levels=(1e-4,), solver="cholmod",
                       **placement):
    """The parameters of a run (JSON values, recorded in the file and compared on resume).

    Exactly one of ``R`` (disc radius) and ``box`` (periodic square side), one
    of ``lam`` and ``l_b``; ``kinds`` from :data:`~femnet.problem.active.KINDS`,
    ``levels`` force levels in ``kappa / l_c^2`` (:func:`check_levels`);
    ``placement`` keywords (:data:`DEFAULTS`, lengths in units of ``L``):
    ``place_radius`` (disc: the load centres' region, a fraction of ``R``),
    ``span`` (segments of a cross pair), ``pair_length`` (random pair,
    default ``l_c``), ``cell_pairs``, ``cell_radius``, ``inclusion_radius``,
    ``window`` ``(r_min, r_max)`` of the decay fit (default ``(0.15, 0.6) R``
    in a disc, ``(0.1, 0.4) W`` in a box).
    """
    from femnet.network.disc import MIN_SEGMENT, check_positive
    if (R is None) == (box is None):
        raise FemnetError("give exactly one of R (a disc) and box (a periodic box)")
    if (lam is None) == (l_b is None):
        raise FemnetError("give exactly one of lam and l_b")
    check_positive(L_over_lc=L_over_lc, L=L, mu=mu, lam=lam, l_b=l_b, R=R, box=box)
    seed = int(seed)
    if not 0 <= seed < 2 ** 63:
        raise FemnetError(f"seed must be an integer in [0, 2^63) (got {seed})")
    unknown = set(placement) - set(DEFAULTS)
    if unknown:
        raise FemnetError(f"unknown placement keyword {sorted(unknown)[0]!r} "
                          f"(expected {', '.join(DEFAULTS)})")
    bad = [k for k in kinds if k not in KINDS]
    if bad or not kinds or len(set(kinds)) < len(kinds):
        raise FemnetError(f"kinds: expected distinct load kinds from {', '.join(KINDS)}, got {list(kinds)}")
    place = {**DEFAULTS, **{k: v for k, v in placement.items() if v is not None}}
    l_c = L / L_over_lc
    size = R if R is not None else box
    if place["pair_length"] is None:
        place["pair_length"] = l_c
    if place["window"] is None:
        place["window"] = [0.15 * size, 0.6 * size] if R is not None else [0.1 * size, 0.4 * size]
    w = [float(v) for v in place["window"]]
    if not (len(w) == 2 and 0 < w[0] < w[1]):
        raise FemnetError(f"window: expected 0 < r_min < r_max, got {place['window']}")
    for key in ("place_radius", "pair_length", "cell_radius", "inclusion_radius"):
        if not (np.isfinite(place[key]) and place[key] > 0):
            raise FemnetError(f"{key}: expected a positive length, got {place[key]}")
    for key in ("span", "cell_pairs"):
        if int(place[key]) != place[key] or place[key] < 1:
            raise FemnetError(f"{key}: expected a positive integer, got {place[key]}")
    return dict(geometry="disc" if R is not None else "periodic", L_over_lc=float(L_over_lc),
                L=float(L), mu=float(mu), R=None if R is None else float(R),
                box=None if box is None else float(box),
                stiffness_kind="lam" if lam is not None else "l_b",
                stiffness_value=float(lam if lam is not None else l_b),
                min_segment=float(MIN_SEGMENT if min_segment is None else min_segment), seed=seed,
                kinds=list(kinds), signs=list(SIGNS), levels=check_levels(levels),
                place_radius=float(place["place_radius"]), span=int(place["span"]),
                pair_length=float(place["pair_length"]), cell_pairs=int(place["cell_pairs"]),
                cell_radius=float(place["cell_radius"]),
                inclusion_radius=float(place["inclusion_radius"]), window=w, solver=str(solver))


def buckling_scale(params):
    """``kappa / l_c^2`` of the run (the unit of its force levels)."""
    from femnet.network.density import stiffness
    l_c = params["L"] / params["L_over_lc"]
    _, kappa, _ = stiffness(l_c, L=params["L"], mu=params["mu"],
                            **{params["stiffness_kind"]: params["stiffness_value"]})
    return kappa / l_c ** 2


def make_network(params, i):
    """Network ``i`` of a run (deterministic in ``params`` and ``i``)."""
    kw = dict(L=params["L"], mu=params["mu"], min_segment=params["min_segment"],
              **{params["stiffness_kind"]: params["stiffness_value"]})
    if params["geometry"] == "disc":
        from femnet.ensemble.runner import network_seed
        from femnet.network import make_disc_network
        return make_disc_network(params["L_over_lc"], R=params["R"],
                                 seed=network_seed(params["seed"], i), **kw)
    from femnet.network.periodic import make_periodic_network
    return make_periodic_network(params["L_over_lc"], params["box"], params["seed"] + int(i), **kw)


def load_rng(params, i, kind):
    """The generator that places ``kind`` on network ``i``."""
    ss = np.random.SeedSequence(params["seed"], spawn_key=(int(i), 1, KINDS.index(kind)))
    return np.random.default_rng(ss)


def place(params, problem, i, kind):
    """``(problem with the unit contractile load of kind on network i, its centre)``."""
    from femnet.problem.active import place_load
    disc = params["geometry"] == "disc"
    return place_load(problem, kind, load_rng(params, i, kind), force=1.0,
                      region=params["place_radius"] * params["R"] if disc else None,
                      span=params["span"], length=params["pair_length"], pairs=params["cell_pairs"],
                      radius=params["inclusion_radius"] if kind == "inclusion" else params["cell_radius"])


def signed(problem, sign):
    """``problem`` with its active forces times ``sign``."""
    from dataclasses import replace
    return replace(problem, pair_force=sign * problem.pair_force, cell_force=sign * problem.cell_force,
                   inclusion_value=sign * problem.inclusion_value)


#: unit boundary strains xx, yy, xy
UNIT_STRAINS = (np.array([[1.0, 0.0], [0.0, 0.0]]), np.array([[0.0, 0.0], [0.0, 1.0]]),
                np.array([[0.0, 0.5], [0.5, 0.0]]))


def strained(problem):
    """The problem under each of :data:`UNIT_STRAINS` (disc: the wall moved by ``e x``)."""
    if problem.box is not None:
        return [problem.with_loads(strain=e) for e in UNIT_STRAINS]
    wall = problem.fix[:, :2].any(axis=1)
    return [problem.with_loads(prescribed=np.where(wall[:, None], problem.points @ e.T, 0.0))
            for e in UNIT_STRAINS]


def network_measures(params, net, p, loads, t0):
    """``dict(scalars (NS,), placement (K, NPL), values (K, S, F, NM))`` of a network
    ``net``, its problem ``p`` and its unit contractile ``loads`` ``[(problem, centre)]``
    (one per kind); ``t0`` when its work began (``time.perf_counter``)."""
    from femnet.analysis import active as am
    from femnet.problem.linear import solve_variants
    kinds, levels = params["kinds"], np.asarray(params["levels"])
    variants = [signed(q, s) for q, _ in loads for s in (1.0, -1.0)] + strained(p)
    sols = solve_variants(p, variants, (params["solver"], {}))
    act, strain_sols = sols[:-3], sols[-3:]
    scale = buckling_scale(params)
    values = np.full((len(kinds), len(SIGNS), len(levels), len(am.MEASURES)), np.nan)
    placement = np.full((len(kinds), len(PLACEMENT)), np.nan)
    virial_err = betti_err = 0.0
    for k, (q, c) in enumerate(loads):
        for s in range(len(SIGNS)):
            sol = act[2 * k + s]
            m = am.active_measures(sol, c, params["window"])
            lhs, rhs = am.virial(sol)
            size = np.abs(m["P"]).max()
            virial_err = max(virial_err, np.abs(lhs - rhs).max() / size)
            for e, se in zip(UNIT_STRAINS, strain_sols):
                betti_err = max(betti_err, abs(np.sum(m["D"] * e) - am.reciprocal_work(sol, se, c))
                                / size)
            F = levels * scale                      # the linear response scaled to each level
            row = np.array([m[name] for name in am.MEASURES])
            per = np.tile(row, (len(levels), 1))
            lin = [am.MEASURES.index(n) for n in ("P_xx", "P_yy", "P_xy", "D_xx", "D_yy", "D_xy")]
            per[:, lin] *= F[:, None]
            per[:, am.MEASURES.index("energy")] *= F ** 2
            per[:, am.MEASURES.index("euler_factor")] /= F
            values[k, s] = per
        nodes, _ = am.active_nodes(act[2 * k])
        pair = q.pair_nodes[0] if len(q.pair_force) == 1 else (-1, -1)
        size = (np.linalg.norm(am.image(p, p.points[pair[1]] - p.points[pair[0]])) if pair[0] >= 0
                else (q.cell_radius[0] if len(q.cell_force) else q.inclusion_radius[0]))
        placement[k] = [pair[0], pair[1], c[0], c[1], size, len(nodes)]
    scalars = np.array([p.n_nodes, p.n_segments, net.l_c, virial_err, betti_err,
                        time.perf_counter() - t0])
    return dict(scalars=scalars, placement=placement, values=values)


def active_result(params, i):
    """What network ``i`` gives the store: :func:`network_measures` or the reason it
    is excluded (:data:`~femnet.ensemble.store.FAIL_REASONS`): the per-network
    function of :func:`run_active`."""
    from femnet.ensemble.runner import refused_as
    from femnet.problem.convert import network_to_problem
    t0 = time.perf_counter()
    try:                                        # a placement may find no candidate, too
        net = make_network(params, i)
        p = network_to_problem(net)
        loads = [place(params, p, i, k) for k in params["kinds"]]
    except FemnetError:
        return "generation"
    return refused_as(lambda: network_measures(params, net, p, loads, t0))

