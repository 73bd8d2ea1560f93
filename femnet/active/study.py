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
(``l_c = L / (L/l_c)`` requested).  Levels up to :data:`LINEAR_FORCE_MAX` are
the linear regime: every level is the unit solution scaled by ``F`` (``P``,
``D`` by ``F``, the energy by ``F^2``, the Euler factor by ``1 / F``; the
ratios unchanged).  A run with a level beyond is *nonlinear*
(:func:`nonlinear_measures`): each kind and sign is one path of the
geometrically nonlinear solve through the levels in increasing order (load
factor ``F / F_max``, continuation from level to level, pairs following their
nodes: :func:`~femnet.nonlinear.problem.solve_problem_path`), every segment
refined until the error estimate is within ``error_tol``, and every point a
stable equilibrium (``path = "track"``: the stability tracking of ``femnet
solve --nonlinear``, the stable branch followed at bifurcations;
``"minimise"``: quasi-static minimisation, each point checked to be a
minimum, which may find a buckled minimum before the path loses stability:
docs/active.md).  Measured at each level in the current
configuration (:mod:`femnet.analysis.active`), plus :data:`LEVEL_MEASURES`: the
transmission against the reference dipole, the *buckled* segments (in
compression, bowed by more than ``bow`` of their chord, :func:`buckled`) and
those compressed beyond their pinned Euler load, the largest bow, the error
estimate and the elements used; the buckled segments' count per radial shell
about the load centre (``radial_bins`` shells out to ``R``, or ``W / 2`` in a
box).  A path that cannot be followed further keeps the levels it reached
(``levels_done``) and says why it ended (``path_end``, "" where it reached the top).
"""

import time

import numpy as np

from femnet.analysis.active import MEASURES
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
#: measures of a level beyond :data:`~femnet.analysis.active.MEASURES` (NaN in a linear run
#: but ``A_ref``): ``A_ref = tr D / tr P_ref`` (``P_ref`` the load's dipole at its reference
#: positions and directions, ``-F d0`` for a pair), segments buckled (:func:`buckled`) and
#: compressed beyond ``pi^2 kappa / l^2``, the largest bow (``abs(offset) / chord``), the error
#: estimate (NaN: not estimated there), the elements of the refined frame
LEVEL_MEASURES = ("A_ref", "n_buckled", "n_over_euler", "max_bow", "error", "elements")
#: the per-level fields of a run's ``values``
VALUE_FIELDS = MEASURES + LEVEL_MEASURES
#: defaults of the nonlinear path: the path (``minimise`` or ``track``), the error estimate's
#: tolerance, elements per segment (``auto`` or a count), the bow of a buckled segment, the
#: radial shells of its distribution (docs/active.md, "The nonlinear regime")
NONLINEAR = dict(path="track", error_tol=1e-3, segment_elements="auto", bow=0.05, radial_bins=8)
#: the memory guard's allowance for the refined frame of a nonlinear path: its dofs over the
#: network's (measured: 7.8 at the most, R = L, L/l_c 29.1, a bond pair at 1000 kappa/l_c^2)
NONLINEAR_DOF_FACTOR = 8
#: the first characters of the reason a path ended before the top level (``path_end``)
PATH_END_CHARS = 300
#: per-network, per-kind placement: the pair's nodes (-1 for cells and inclusions), centre,
#: size (pair length, cell or inclusion radius), nodes loaded
PLACEMENT = ("node_i", "node_j", "centre_x", "centre_y", "size", "n_loaded")
#: default placement and fit lengths, in units of L (None: derived, see make_active_params)
DEFAULTS = dict(place_radius=0.25, span=2, pair_length=None, cell_pairs=6, cell_radius=0.1,
                inclusion_radius=0.15, window=None)


def check_levels(levels):
    """The force levels as floats (in ``kappa / l_c^2``), each positive; a run beyond
    :data:`LINEAR_FORCE_MAX` (a nonlinear path) needs them increasing."""
    levels = [float(v) for v in np.ravel(levels)]
    if not levels or not all(np.isfinite(v) and v > 0 for v in levels):
        raise FemnetError(f"{arg('levels')}: expected positive force levels, got {levels}")
    if is_nonlinear(levels) and np.any(np.diff(levels) <= 0):
        raise FemnetError(f"{arg('levels')}: levels beyond {LINEAR_FORCE_MAX:g} kappa/l_c^2 are one "
                          f"nonlinear path: give them increasing, got {levels}")
    return levels


def is_nonlinear(levels):
    """Whether force levels go beyond the linear regime (:data:`LINEAR_FORCE_MAX`)."""
    return bool(np.max(levels) > LINEAR_FORCE_MAX)


def make_active_params(L_over_lc, seed, R=None, box=None, lam=None, l_b=None, L=1.0, mu=1.0,
                       min_segment=None, kinds=KINDS[:4], levels=(1e-4,), solver="cholmod",
                       path=None, error_tol=None, segment_elements=None, bow=None, radial_bins=None,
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
    in a disc, ``(0.1, 0.4) W`` in a box); the nonlinear path's ``path``,
    ``error_tol``, ``segment_elements``, ``bow``, ``radial_bins`` (None: :data:`NONLINEAR`).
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
    nl = {**NONLINEAR, **{k: v for k, v in dict(path=path, error_tol=error_tol, segment_elements=segment_elements,
                                                bow=bow, radial_bins=radial_bins).items() if v is not None}}
    if nl["path"] not in ("minimise", "track"):
        raise FemnetError(f"path: expected minimise or track, got {nl['path']!r}")
    if not (np.isfinite(nl["error_tol"]) and nl["error_tol"] > 0):
        raise FemnetError(f"error_tol: expected a positive number, got {nl['error_tol']}")
    if nl["segment_elements"] != "auto" and (isinstance(nl["segment_elements"], bool) or
                                            int(nl["segment_elements"]) != nl["segment_elements"]
                                            or nl["segment_elements"] < 1):
        raise FemnetError(f"segment_elements: expected auto or a positive integer, got "
                          f"{nl['segment_elements']!r}")
    if not (np.isfinite(nl["bow"]) and nl["bow"] > 0) or int(nl["radial_bins"]) != nl["radial_bins"] \
            or nl["radial_bins"] < 1:
        raise FemnetError(f"bow, radial_bins: expected a positive bow and count, got {nl['bow']}, "
                          f"{nl['radial_bins']}")
    levels = check_levels(levels)
    return dict(geometry="disc" if R is not None else "periodic", L_over_lc=float(L_over_lc),
                L=float(L), mu=float(mu), R=None if R is None else float(R),
                box=None if box is None else float(box),
                stiffness_kind="lam" if lam is not None else "l_b",
                stiffness_value=float(lam if lam is not None else l_b),
                min_segment=float(MIN_SEGMENT if min_segment is None else min_segment), seed=seed,
                kinds=list(kinds), signs=list(SIGNS), levels=levels,
                place_radius=float(place["place_radius"]), span=int(place["span"]),
                pair_length=float(place["pair_length"]), cell_pairs=int(place["cell_pairs"]),
                cell_radius=float(place["cell_radius"]),
                inclusion_radius=float(place["inclusion_radius"]), window=w, solver=str(solver),
                solve="nonlinear" if is_nonlinear(levels) else "linear", path=str(nl["path"]),
                error_tol=float(nl["error_tol"]),
                segment_elements=nl["segment_elements"] if nl["segment_elements"] == "auto"
                else int(nl["segment_elements"]), bow=float(nl["bow"]), radial_bins=int(nl["radial_bins"]))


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
        from femnet.runs.runner import network_seed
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
    values = np.full((len(kinds), len(SIGNS), len(levels), len(VALUE_FIELDS)), np.nan)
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
            values[k, s, :, :len(am.MEASURES)] = per
            values[k, s, :, VALUE_FIELDS.index("A_ref")] = m["A"]
        nodes, _ = am.active_nodes(act[2 * k])
        pair = q.pair_nodes[0] if len(q.pair_force) == 1 else (-1, -1)
        size = (np.linalg.norm(am.image(p, p.points[pair[1]] - p.points[pair[0]])) if pair[0] >= 0
                else (q.cell_radius[0] if len(q.cell_force) else q.inclusion_radius[0]))
        placement[k] = [pair[0], pair[1], c[0], c[1], size, len(nodes)]
    scalars = np.array([p.n_nodes, p.n_segments, net.l_c, virial_err, betti_err,
                        time.perf_counter() - t0])
    B = params["radial_bins"]
    shell = [shell_index(params, p, c) for _, c in loads]
    shells = np.array([np.bincount(i[i >= 0], minlength=B) for i in shell], float).reshape(len(kinds), B)
    return dict(scalars=scalars, placement=placement, values=values,
                radial=np.full((len(kinds), len(SIGNS), len(levels), B), np.nan), shells=shells,
                levels_done=np.full((len(kinds), len(SIGNS)), len(levels)),
                path_end=np.full((len(kinds), len(SIGNS)), "", dtype=object))




def shell_index(params, problem, centre):
    """(m,) the radial shell of every segment's midpoint (reference, minimum image) about
    ``centre``: ``radial_bins`` equal shells out to ``R`` (disc) or ``W / 2`` (box); -1
    beyond."""
    from femnet.problem.active import image
    B = params["radial_bins"]
    rmax = params["R"] if params["geometry"] == "disc" else 0.5 * params["box"]
    mid = problem.points[problem.segments[:, 0]] + 0.5 * problem.segment_vectors()
    r = np.linalg.norm(image(problem, mid - np.asarray(centre, float)), axis=1)
    k = np.floor(r / rmax * B).astype(np.int64)
    return np.where(k < B, k, -1)


def buckled(state, kappa, bow):
    """``(buckled (m,), over_euler (m,))`` of a :class:`~femnet.nonlinear.problem.NonlinearState`:
    segments in compression whose shape lies farther than ``bow`` of their chord from it
    (:func:`~femnet.nonlinear.problem.segment_bows`), and segments compressed beyond
    their pinned Euler load ``pi^2 kappa / l^2`` (``l`` the reference length)."""
    sol = state.solution
    N = np.asarray(sol.axial_force)
    l = sol.geometry.segment_lengths()
    return (N < 0) & (state.bow > bow), -N > np.pi ** 2 * np.asarray(kappa) / l ** 2


def reference_trace(problem, centre):
    """``tr P_ref`` of the problem's active forces at their reference positions and
    directions (about ``centre``, minimum images), per its forces' own magnitude."""
    from femnet.problem.active import active_forces, image
    from femnet.problem.linear import with_active_supports
    q = with_active_supports(problem)
    f = active_forces(q).nodal(q.points)
    return float(np.sum(image(q, q.points - np.asarray(centre, float)) * f))


def nonlinear_measures(params, net, p, loads, t0):
    """What :func:`network_measures` gives, for a run beyond the linear regime: the
    linear solve first (its identities, and the refusal of floppy networks), then one
    nonlinear path per kind and sign through every level (module text); ``levels_done``
    (K, S) the levels each path reached."""
    from femnet.analysis import active as am
    from femnet.nonlinear.newton import NewtonOptions
    from femnet.nonlinear.problem import solve_problem_path
    levels = np.asarray(params["levels"])
    lin = network_measures(dict(params, levels=levels[:1].tolist()), net, p, loads, t0)
    K, S, F, B = len(loads), len(SIGNS), len(levels), params["radial_bins"]
    values = np.full((K, S, F, len(VALUE_FIELDS)), np.nan)
    radial = np.full((K, S, F, B), np.nan)
    done = np.zeros((K, S), np.int64)
    end = np.full((K, S), "", dtype=object)       # why a path ended before the top level
    scale, top = buckling_scale(params), float(levels[-1])
    opts = NewtonOptions(solver=(params["solver"], {}),
                         on_indefinite="shift" if params["path"] == "minimise" else "track")
    kappa = p.kappa
    virial_err = 0.0
    for k, (q, c) in enumerate(loads):
        shell = shell_index(params, p, c)
        ref = reference_trace(q, c)
        for s, sign in enumerate((1.0, -1.0)):
            def record(f, state, k=k, s=s, sign=sign):
                nonlocal virial_err
                sol = state.solution
                m = am.active_measures(sol, c, params["window"], state.end_forces)
                lhs, rhs = am.virial(sol, state.end_forces)
                virial_err = max(virial_err, float(np.abs(lhs - rhs).max() / np.abs(m["P"]).max()))
                b, over = buckled(state, kappa, params["bow"])
                trD = m["D_xx"] + m["D_yy"]
                values[k, s, f] = [m[name] for name in am.MEASURES] + [
                    trD / (sign * levels[f] * scale * ref), int(b.sum()), int(over.sum()), float(state.bow.max()),
                    state.error, int(state.sub.counts.sum())]
                radial[k, s, f] = np.bincount(shell[b & (shell >= 0)], minlength=B)
                done[k, s] = f + 1
            try:
                solve_problem_path(signed(q, sign * top * scale), levels / top, record, options=opts,
                                   segment_elements=params["segment_elements"], error_tol=params["error_tol"])
            except FemnetError as exc:  # the path ends here: the levels reached are kept
                end[k, s] = str(exc).splitlines()[0][:PATH_END_CHARS]
    lin["scalars"][3] = max(lin["scalars"][3], virial_err)
    lin["scalars"][-1] = time.perf_counter() - t0
    return dict(lin, values=values, radial=radial, levels_done=done, path_end=end)


def active_result(params, i):
    """What network ``i`` gives the store: :func:`network_measures` or the reason it
    is excluded (:data:`~femnet.runs.store.FAIL_REASONS`): the per-network
    function of :func:`run_active`."""
    from femnet.runs.runner import refused_as
    from femnet.problem.convert import network_to_problem
    t0 = time.perf_counter()
    try:                                        # a placement may find no candidate, too
        net = make_network(params, i)
        p = network_to_problem(net)
        loads = [place(params, p, i, k) for k in params["kinds"]]
    except FemnetError:
        return "generation"
    measure = nonlinear_measures if params.get("solve") == "nonlinear" else network_measures
    return refused_as(lambda: measure(params, net, p, loads, t0))

