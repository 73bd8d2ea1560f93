"""``femnet greens``: many sources per periodic network, one factorization each.

Network ``i`` of a run with master seed ``s`` is the bulk generator's network
of seed ``s + i`` (:func:`femnet.network.periodic.make_periodic_network`,
exactly what ``femnet bulk --seed s`` measures moduli on, so the continuum
reference uses the same networks' G and nu); its sources are drawn with
``numpy.random.SeedSequence(s, spawn_key=(i,))``.  The network is pinned at
one node per cluster (``compile_model(net, hold_clusters=True)``), factored once,
and the right-hand sides of its sources
(:func:`~femnet.greens.sources.source_columns`) are solved in blocks of
columns whose size is set by the network's size alone (memory), so results
do not depend on where or in what order networks run.  Node displacements
have their mean translation removed.

The run itself (batches ``i % 64``, strict order, atomic rewrites, lock,
process pool or Dask, progress bar, resume after kill -9) is
:func:`femnet.runs.runner.run_ensemble`, given :func:`greens_result` as
its per-network function (``problem = "greens"`` in the parameters names the
run in its file).
"""

import importlib.util

import numpy as np

from femnet.bulk.backbone import rigid_backbone
from femnet.bulk.ensemble import make_network
from femnet.bulk.moduli import moduli
from femnet.bulk.tensor import elastic_tensor
from femnet.ensemble.grid import Grid
from femnet.ensemble.grid3d import Grid3D, SCALAR_FIELDS3
from femnet.ensemble.runner import make_params
from femnet.ensemble.store import DEFAULT_BATCHES, Store
from femnet.errors import FemnetError, FloppyNetworkError
from femnet.frame.factorized import factorize
from femnet.frame.response import compile_model
from femnet.greens.binning import bin_sources, empty_accumulators
from femnet.greens.binning3d import bin_sources3d, empty_accumulators3d
from femnet.greens.sources import axes, draw_sources, perpendiculars, source_columns
from femnet.network.periodic import as_box, make_periodic_network
from femnet.network.rods3d import rod_number
from femnet.runs.runner import network_seed, refused_as, run_ensemble
from femnet.solvers.base import DEFAULT_SOLVER
from femnet.timing import stage

#: default contraction threshold (units of l_c): the disc ensembles' (femnet
#: ensemble), so near fields compare like for like; femnet bulk --min-segment 1e-3
#: then measures the moduli of exactly these networks
DEFAULT_MIN_SEGMENT = 1e-3
#: direct solvers only (one factorization, many columns)
SOLVERS = ("cholespy", "cholmod", "superlu")
#: memory budget of one column block's element arrays (bytes)
BLOCK_BYTES = 256e6


def available_solver(name=None):
    """``name`` (default the name of :data:`~femnet.solvers.base.DEFAULT_SOLVER`), checked to be a direct solver
    whose package is installed."""
    if name is None:
        name = DEFAULT_SOLVER[0]
    if name not in SOLVERS:
        raise FemnetError(f"greens needs a direct solver ({', '.join(SOLVERS)}), not {name!r}")
    need = {"cholespy": "cholespy", "cholmod": "cvxopt"}.get(name)
    if need and importlib.util.find_spec(need) is None:
        raise FemnetError(f"solver {name} needs the package {need}: pip install {need}")
    return name


def make_greens_params(L_over_lc, box, n_sources, seed, lam=None, l_b=None, L=1.0, mu=1.0,
                       min_segment=None, dipole=True, nr=None, nt=64, nc=24, n_batches=None,
                       solver=None, dim=2, capture=None, rod_count=None):
    """Parameter dict of a greens run (the disc keys plus ``problem, box, n_sources, dipole``).

    The grid radius ``R`` is ``box / 2`` (minimum image); ``nr`` defaults to
    ``round(10 box / L)`` bins (width L/20 as the disc's 20 bins over R = L).
    ``dim=3``: random rods in the cubic box (``problem = "greens3d"``, keys
    ``dim``, ``capture``, the rods' capture distance, default
    :data:`femnet.network.rods3d.CAPTURE` ``l_c``, and ``rod_count``, the
    generator's rod number, :func:`~femnet.network.rods3d.rod_number`: None
    leaves it to the file, ``"exact"`` for a new one, the file's own on resume,
    ``"uniform"`` for files written before it existed, and ``factor_scheme``,
    None: ``"shared"`` for a new file, the file's own on resume,
    :data:`femnet.ensemble.store.FACTOR_SCHEMES`); ``nt`` is then the number
    of ``cos theta`` bins (16 when left at the 2D default 64,
    :mod:`femnet.ensemble.grid3d`) and ``nc`` is unused (recorded as 1).
    """

    box = float(box)
    if dim not in (2, 3):
        raise FemnetError(f"dim must be 2 or 3 (got {dim})")
    if dim == 2:
        if capture is not None or rod_count is not None:
            raise FemnetError("capture and rod_count apply to 3D rods only (dim=3)")
        as_box(box, L)
    else:
        capture = rod_number(L_over_lc, box, L, capture, rod_count or "exact")[1]  # checks box, capture, rod_count
        nt = 16 if nt == 64 else nt
        nc = 1
    n_sources = int(n_sources)
    if n_sources < 1:
        raise FemnetError(f"n_sources must be >= 1 (got {n_sources})")
    solver = available_solver(solver)
    nr = int(round(10 * box / L)) if nr is None else nr
    p = make_params(L_over_lc, 0.5 * box, seed, lam=lam, l_b=l_b, L=L, mu=mu,
                    min_segment=DEFAULT_MIN_SEGMENT if min_segment is None else min_segment,
                    nr=nr, nt=nt, nc=nc, n_batches=DEFAULT_BATCHES if n_batches is None else n_batches,
                    solver=solver)
    p.update(problem="greens", box=box, n_sources=n_sources, dipole=int(bool(dipole)))
    if dim == 3:
        p.update(problem="greens3d", dim=3, capture=float(capture), rod_count=rod_count,
                 factor_scheme=None)
    return p


def greens_network(params, i):
    """Network ``i``: the bulk generator with seed ``seed + i``."""
    return make_periodic_network(
        params["L_over_lc"], params["box"], int(params["seed"]) + int(i), L=params["L"],
        mu=params["mu"], min_segment=params["min_segment"],
        **{params["stiffness_kind"]: params["stiffness_value"]})


def source_rng(params, i):
    return np.random.default_rng(network_seed(params["seed"], i))


def block_size(n_segments, n_sources):
    """Sources per column block: element arrays (m, 6, 3 b) within BLOCK_BYTES."""
    return int(np.clip(BLOCK_BYTES // (n_segments * 6 * 3 * 8 * 2), 1, n_sources))


def source_blocks(net, nodes, filaments, solver=DEFAULT_SOLVER[0], dipole=True, perp=None,
                  prepared=None):
    """Factor ``net`` once and solve its sources' columns block by block.

    Yields per block ``(net, nodes, filaments, U, Eseg, Etot)``: the network,
    the block's sources, mean-free node displacements ``U`` (n, dim, 3 S),
    segment (stretch, bend) energies ``Eseg`` (m, 2, 3 S; 3D: twist counted
    with bend) and total energies ``Etot`` (3 S,), columns as
    :func:`~femnet.greens.sources.source_columns` (dipole columns NaN
    without ``dipole``; 3D: ``perp`` (S, 3) the perpendicular force
    directions).  The network is compiled with one node per cluster held
    and, in 3D, the free spins of straight fibres removed
    (``compile_model(net, hold_clusters=True)``).  Every column is checked
    like a disc solve: the solver's residual and the energy balance
    (:meth:`~femnet.frame.factorized.Factorization.check_energy`).
    ``prepared``: a :class:`~femnet.frame.factorized.Factorization` of that
    model (the 3D backbone's, :attr:`femnet.bulk.backbone.BackboneReport.system`),
    used instead of factoring again.
    """
    with stage("factor"):                     # pinning, dofs, elements, factorization
        fz = prepared if prepared is not None else \
            factorize(compile_model(net, hold_clusters=True), (solver, {}))
    dofs, system = fz.dofs, fz.system
    b = block_size(net.n_segments, len(nodes))
    for a in range(0, len(nodes), b):
        nd, fl = nodes[a:a + b], filaments[a:a + b]
        S = len(nd)
        B, dip = source_columns(net, dofs, system, nd, fl, dipole, None if perp is None else perp[a:a + b])
        imposed = None if dip is None else (dip[0], dip[1] + 2 * S, dip[2])
        X, _, e = fz.solve_energies(B, imposed)
        t = dofs.trans[..., None]
        U = np.where(t >= 0, X[np.maximum(dofs.trans, 0)], 0.0)                 # (n, dim, k)
        U -= U.mean(axis=0)
        Eseg = np.stack([e["stretch"], e["bend"] + e["twist"]], axis=1)         # (m, 2, k)
        Etot = Eseg.sum(axis=(0, 1))
        fz.check_energy(B, X, Etot, imposed)
        if dip is None:
            U = np.concatenate([U, np.full(U.shape[:2] + (S,), np.nan)], axis=2)
            Eseg = np.concatenate([Eseg, np.full(Eseg.shape[:2] + (S,), np.nan)], axis=2)
            Etot = np.concatenate([Etot, np.full(S, np.nan)])
        yield net, nd, fl, U, Eseg, Etot


def solve_sources(net, nodes, filaments, grid, solver=DEFAULT_SOLVER[0], dipole=True):
    """Accumulators (:func:`~femnet.greens.binning.empty_accumulators`) of the
    sources ``nodes`` (axes ``filaments``) of ``net``: :func:`source_blocks`
    binned by :func:`~femnet.greens.binning.bin_sources`."""
    acc = empty_accumulators(grid)
    for pnet, nd, fl, U, Eseg, Etot in source_blocks(net, nodes, filaments, solver, dipole):
        bin_sources(pnet, nd, fl, U, Eseg, Etot, grid, acc)
    return acc


def greens_result(params, i, grid=None):
    """Accumulators of network ``i`` of a greens run, or why it is excluded (str):
    the per-network function :func:`run_greens` gives the ensemble runner."""
    if grid is None:
        grid = Grid.of(params)
    try:
        with stage("generate"):
            net = greens_network(params, i)
    except FemnetError:
        return "generation"
    try:
        nodes, fils = _sources(params, i, net)
    except FemnetError:
        return "generation"
    solver = available_solver(params["solver"])      # a missing package is an error, not a failure
    return refused_as(lambda: solve_sources(net, nodes, fils, grid, solver, bool(params["dipole"])))


def generation_failure(params, i):
    """Why network ``i`` of a greens run failed to generate or to supply its
    sources (the message the run counted as ``generation``), or None: both
    redone here, for the error of a run in which every network failed (3D:
    the generation alone; its sources come from the backbone)."""
    try:
        if params.get("problem") == "greens3d":
            greens3d_network(params, i)
        else:
            _sources(params, i, greens_network(params, i))
    except FemnetError as exc:
        return str(exc)
    return None


def backbone_failure(params, i):
    """Why the rigid-backbone pruning of 3D network ``i`` refused it, or why its
    backbone could not supply the sources (a run counts both as ``solve``), or
    None: redone here, for the error of a run in which every network failed."""
    try:
        bone, _ = rigid_backbone(greens3d_network(params, i), solver=available_solver(params["solver"]))
        draw_sources(bone, source_rng(params, i), int(params["n_sources"]))
    except FemnetError as exc:
        return str(exc)
    return None


def _sources(params, i, net):
    return draw_sources(net, source_rng(params, i), int(params["n_sources"]))


def greens3d_network(params, i):
    """Network ``i`` of a 3D run: the rods of ``femnet bulk --dim 3`` with seed
    ``seed + i`` (:func:`femnet.bulk.ensemble.make_network`)."""
    return make_network(params["L_over_lc"], [params["box"]] * 3, int(params["seed"]) + int(i), dim=3,
                        L=params["L"], mu=params["mu"], min_segment=params["min_segment"],
                        capture=params["capture"], rod_count=params["rod_count"],
                        **{params["stiffness_kind"]: params["stiffness_value"]})


def solve_sources3d(net, params, i, grid):
    """Accumulators of 3D network ``i`` (:mod:`femnet.ensemble.grid3d`).

    The network is pruned to its rigid backbone
    (:func:`femnet.bulk.backbone.rigid_backbone`, what was removed counted in
    the scalars) and factored once: the factor that certified the backbone
    serves its moduli and its sources (one dof map).  Its moduli are measured
    (:func:`femnet.bulk.tensor.elastic_tensor`, isotropic projection :func:`femnet.bulk.moduli.moduli`), its sources drawn
    among the backbone's crosslinks of two rods, each with a perpendicular
    direction (:func:`~femnet.greens.sources.perpendiculars`, same rng), then
    solved by :func:`source_blocks` and binned beside the continuum of the
    measured G and nu (:func:`~femnet.greens.binning3d.bin_sources3d`).
    """

    solver = available_solver(params["solver"])
    with stage("backbone"):
        bone, report = rigid_backbone(net, solver=solver)
    with stage("moduli"):                  # one factorization: the backbone's (the same dof map)
        bs = elastic_tensor(bone, solver=(solver, {}), prepared=report.system)
    if bs.status == "floppy":
        raise FloppyNetworkError("backbone floppy under a macroscopic strain")
    m = moduli(bs.C)
    rng = source_rng(params, i)
    nodes, fils = draw_sources(bone, rng, int(params["n_sources"]))
    perp = perpendiculars(axes(bone, fils), rng)
    acc = empty_accumulators3d(grid)
    n_free, done = 0, 0
    E = np.zeros(3)
    for pnet, nd, fl, U, Eseg, Etot in source_blocks(bone, nodes, fils, solver, bool(params["dipole"]), perp,
                                                     report.system):
        sl = slice(done, done + len(nd))
        done += len(nd)
        n_free += int(bin_sources3d(pnet, nd, fl, perp[sl], U, Eseg, grid, acc, m["G"], m["nu"]).sum())
        E += Etot.reshape(3, len(nd)).sum(axis=1)
    row = dict(networks=1, sources=len(nodes), l_c=net.l_c, n_nodes_generated=net.n_nodes,
               n_nodes=bone.n_nodes, n_segments=bone.n_segments,
               removed_filaments=report.removed_filaments, removed_segments=report.removed_segments,
               removed_nodes=report.removed_nodes, backbone_rounds=report.rounds, n_spins=bs.n_spins,
               G=m["G"], K=m["K"], nu=m["nu"], aniso=m["aniso"], G_sq=m["G"] ** 2, nu_sq=m["nu"] ** 2,
               n_free=n_free, E_par=E[0], E_perp=E[1], E_dip=E[2])
    acc["scalars"] = np.array([row[k] for k in SCALAR_FIELDS3], dtype=float)
    return acc


def greens3d_result(params, i, grid=None):
    """Accumulators of 3D network ``i`` or why it is excluded (str): the
    per-network function of a ``problem = "greens3d"`` run."""
    grid = Grid3D.of(params) if grid is None else grid
    try:
        with stage("generate"):
            net = greens3d_network(params, i)
    except FemnetError:
        return "generation"
    return refused_as(lambda: solve_sources3d(net, params, i, grid))


def run_greens(path, n, params, **kw):
    """Run (or resume, or extend) ``n`` networks of a greens run into ``path``
    (2D, or 3D for ``problem = "greens3d"``); keywords as
    :func:`femnet.runs.runner.run_ensemble`."""
    result = greens3d_result if params.get("problem") == "greens3d" else greens_result
    return run_ensemble(path, n, params, result=result, store_type=Store, **kw)
