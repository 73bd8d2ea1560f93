r"""Solve a :class:`~femnet.problem.model.Problem` (linear statics).

The problem goes through the same frame layer as the generated networks:
:func:`~femnet.frame.response.compile_model` (supports, crosslink kinds,
segments + rotational springs) and its one
:func:`~femnet.frame.factorized.factorize` (scaled CHOLMOD with refinement,
the energy-norm residual <= 1e-10 and the floppy probe).

Loads.  Nodal forces and moments enter the right-hand side.  A prescribed
support displacement and, in a periodic box, the affine displacement
``E (shift * box)`` of a segment's far image enter as imposed element end
displacements ``d0`` (energy ``1/2 (P x + d0)^T K_e (P x + d0)``, load
``-P^T K_e d0``), so the unknowns are total displacements.

Periodic problems without translation supports: the net applied force is
balanced by an equal and opposite force spread evenly over all nodes, one
node is held while solving (the translation null mode), and the mean node
displacement is then set to zero.  The network must be one connected piece
(several pieces would translate freely against each other).

3D problems take the same path: nodes carry three translations and every
fibre end a rotation vector; the free spin of straight fibres between ball
joints is removed and reported (:func:`~femnet.frame.nullspace.remove_spins`),
and a load with a torque about such a fibre's axis is refused.

Checks: energy balance ``E = 1/2 x.f + 1/2 sum_e d0_e . K_e d_e`` (Clapeyron
with imposed displacements) to 1e-8; a singular stiffness is diagnosed
(:func:`diagnose_mechanism`) and reported with the fibres and nodes that move,
unless its softest mode stores energy
(:func:`~femnet.solvers.direct.singular_mode_quotient`): then it is a rigid
problem beyond double precision, refused as ill-conditioned.  Problems far
from unit scales are solved in their own units (:func:`problem_units`).
"""

import math
from dataclasses import replace

import numpy as np
import scipy.sparse as sp

from femnet.errors import FemnetError, FloppyNetworkError, IllConditionedError, arg
from femnet.frame.assembly import scatter
from femnet.frame.dofs import SPRING, dof_nodes
from femnet.frame.forces import element_end_forces
from femnet.frame.factorized import factorize
from femnet.frame.loads import LoadCase, dipole_columns
from femnet.frame.nullspace import fibre_axes
from femnet.frame.response import compile_model
from femnet.frame.response import solve as solve_cases
from femnet.frame.solution import FIELD
from femnet.frame.graph import component_labels, representatives
from femnet.problem.active import active_forces, check_active, with_inclusion_supports
from femnet.problem.contract import contract
from femnet.problem.model import Problem, crosslink_nodes
from femnet.solvers.base import DEFAULT_SOLVER
from femnet.solvers.direct import MECHANISM_TOL, beyond_double, shifted_solver, singular_mode_quotient


def _fmt(idx, limit=8):
    idx = [int(i) for i in idx]
    s = ", ".join(map(str, idx[:limit]))
    return f"[{s}{', ...' if len(idx) > limit else ''}] ({len(idx)})" if len(idx) > limit else f"[{s}]"


def fibres_of_nodes(problem, nodes):
    on = np.isin(problem.segments, nodes).any(axis=1)
    return np.unique(problem.filament[on])


def check_supports(problem):
    """Refuse, before any factorization, pieces that no support can hold.

    Non-periodic: every connected piece needs a fixed x and a fixed y (3D:
    and z), and something against rotation: a clamp (``theta``), or in 2D
    translations fixed at two nodes, in 3D at nodes that do not all lie on
    one line (about which the piece would turn; a piece that lies on that
    line itself only spins, which :func:`~femnet.frame.nullspace.remove_spins`
    handles).  Periodic without translation supports: one connected piece
    only.  Returns the nodes to hold while solving (periodic) or an empty array.
    """
    lab = component_labels(problem.n_nodes, *problem.segments.T)
    n_comp = int(lab.max()) + 1
    fix = problem.fix
    dim = problem.dim
    if problem.periodic and not fix[:, :dim].any():
        if n_comp > 1:
            sizes = np.bincount(lab)
            small = np.nonzero(lab == np.argsort(sizes)[0])[0]
            raise FloppyNetworkError(
                f"periodic problem falls apart into {n_comp} unconnected pieces that translate "
                f"freely against each other (e.g. nodes {_fmt(small)}, fibres "
                f"{_fmt(fibres_of_nodes(problem, small))})")
        return np.array([0])
    if problem.periodic:
        return np.zeros(0, np.int64)
    for what, has in zip("xyz", fix[:, :dim].T):
        held = np.zeros(n_comp, bool)
        held[lab[has]] = True
        if not held.all():
            c = np.nonzero(~held)[0][0]
            nodes = np.nonzero(lab == c)[0]
            kind = "a free body" if not (fix[nodes, :dim].any()) else f"free to slide in {what}"
            raise FloppyNetworkError(
                f"fibres {_fmt(fibres_of_nodes(problem, nodes))} (nodes {_fmt(nodes)}) are {kind}: "
                f"no support fixes {what} in that piece")
    held_nodes = fix[:, :dim].any(axis=1)
    clamped = np.zeros(n_comp, bool)
    clamped[lab[fix[:, dim]]] = True
    if dim == 3:
        _check_axis_rotation(problem, lab, held_nodes, clamped)
        return np.zeros(0, np.int64)
    # rotation about a single held node
    n_held = np.bincount(lab[held_nodes], minlength=n_comp)
    bad = (n_held == 1) & ~clamped
    if bad.any():
        c = np.nonzero(bad)[0][0]
        nodes = np.nonzero(lab == c)[0]
        pin = nodes[held_nodes[nodes]][0]
        raise FloppyNetworkError(
            f"fibres {_fmt(fibres_of_nodes(problem, nodes))} rotate freely about node {pin}, "
            "their only support (fix theta there or support a second node)")
    return np.zeros(0, np.int64)


#: a node is on the line through a piece's supported nodes within this times the
#: coordinate scale (the largest ``|points|``)
LINE_TOL = 1e-12


def _check_axis_rotation(problem, lab, held_nodes, clamped):
    """3D: refuse an unclamped piece whose supported nodes all lie on one line
    (one node: any line through it) while some node of the piece is off it:
    the piece turns rigidly about that line.  Vectorised over the pieces
    ``lab`` (n,) labels them, ``held_nodes`` (n,) and ``clamped`` (pieces,) bool."""
    pts = np.asarray(problem.points, float)
    n_comp = len(clamped)
    hn = np.nonzero(held_nodes)[0]          # every piece has a supported node (checked before)
    first = np.full(n_comp, len(pts))
    np.minimum.at(first, lab[hn], hn)                           # first supported node per piece
    rel = pts[hn] - pts[first[lab[hn]]]
    order = np.lexsort(((rel ** 2).sum(axis=1), lab[hn]))
    group = lab[hn[order]]
    last = np.append(np.nonzero(group[1:] != group[:-1])[0], len(group) - 1)
    far = np.empty(n_comp, np.int64)
    far[group[last]] = hn[order][last]                          # the supported node farthest from it
    axis = pts[far] - pts[first]
    norm = np.linalg.norm(axis, axis=1)
    axis = np.divide(axis, norm[:, None], out=np.zeros_like(axis), where=norm[:, None] > 0)
    tol = LINE_TOL * max(float(np.abs(pts).max()), np.finfo(float).tiny)
    node_rel = pts - pts[first[lab]]
    # distance from the line (axis 0, one supported point: from that point)
    off = np.linalg.norm(node_rel - (node_rel * axis[lab]).sum(axis=1)[:, None] * axis[lab],
                         axis=1) > tol
    off_held = np.bincount(lab[off & held_nodes], minlength=n_comp) > 0
    off_any = np.bincount(lab[off], minlength=n_comp) > 0
    bad = ~clamped & ~off_held & off_any
    if bad.any():
        c = np.nonzero(bad)[0][0]
        nodes = np.nonzero(lab == c)[0]
        raise FloppyNetworkError(
            f"fibres {_fmt(fibres_of_nodes(problem, nodes))} rotate freely about the line through "
            f"their supported nodes {_fmt(nodes[held_nodes[nodes]])} (fix theta at one, or "
            "support a node off that line)")


def diagnose_mechanism(problem, dofs, system, tol=1e-3):
    """Nodes and fibres moved by the softest mode of a singular stiffness.

    Three inverse-iteration steps with ``K + 1e-10 diag(K)`` (factorizable
    even when ``K`` is singular) on a fixed random start converge to the null
    space; dofs with more than ``tol`` of the mode's largest scaled amplitude
    are reported.  Returns ``(nodes, fibres)``.
    """
    diag = system.diagonal()
    d = 1.0 / np.sqrt(np.where(diag > 0, diag, 1.0))
    Kr = (system.csr() + sp.diags(1e-10 * np.where(diag > 0, diag, 1.0))).tocoo()
    solve = shifted_solver(Kr.row, Kr.col, Kr.data, dofs.n_dof)
    y = np.random.default_rng(0).standard_normal(dofs.n_dof)
    for _ in range(3):
        y = solve(y)
        y /= np.linalg.norm(y / d)
    amp = np.abs(y / d)
    moving = amp > tol * amp.max()
    is_trans = np.zeros(dofs.n_dof, bool)
    is_trans[:dofs.n_trans] = True
    nodes = np.unique(dof_nodes(problem, dofs)[moving & is_trans])
    rot_moving = np.zeros(problem.n_segments, bool)
    for end in (0, 1):
        r = dofs.elem[:, dofs.rotation_columns(end)]
        rot_moving |= (moving[np.maximum(r, 0)] & (r >= 0)).any(axis=1)
    fibres = np.unique(np.concatenate([problem.filament[rot_moving],
                                       fibres_of_nodes(problem, nodes)]))
    return nodes, fibres


def _with_held(problem, held):
    if not len(held):
        return problem
    fix = problem.fix.copy()
    fix[held, :problem.dim] = True
    return problem.with_loads(fix=fix)


def imposed_end_displacements(problem):
    """(m, 2 w) imposed end displacements (``w = dim + n_rot_comp``: 3 in 2D,
    6 in 3D; translation columns ``:dim`` and ``w:w + dim``): prescribed
    supports, strain images."""
    a, b = problem.segments.T
    dim = problem.dim
    w = 3 if dim == 2 else 6
    fixed_t = problem.fix[:, :dim]
    pres = np.where(fixed_t, problem.prescribed, 0.0)
    d0 = np.zeros((problem.n_segments, 2 * w))
    d0[:, :dim] = pres[a]
    d0[:, w:w + dim] = pres[b]
    if problem.strain is not None and problem.box is not None:
        d0[:, w:w + dim] += (problem.shift * problem.box) @ np.asarray(problem.strain, float).T
    return d0


def rotation_dof(problem, dofs, node, fibre):
    """Rotation dofs of ``fibre`` at ``node`` (arrays (k,)): (k,) in 2D, (k, 3)
    in 3D (the components of the rotation vector); -1 where clamped (3D: or
    the component fixed to remove a spin, :func:`~femnet.frame.nullspace.remove_spins`).

    Raises :class:`FemnetError` if a fibre does not pass through its node.
    """
    n = problem.n_nodes
    keys = np.concatenate([problem.filament * n + problem.segments[:, 0],
                           problem.filament * n + problem.segments[:, 1]])
    rots = np.concatenate([dofs.elem[:, dofs.rotation_columns(0)],
                           dofs.elem[:, dofs.rotation_columns(1)]])
    if dofs.dim == 2:
        rots = rots[:, 0]
    order = np.argsort(keys, kind="stable")
    keys, rots = keys[order], rots[order]
    want = np.asarray(fibre, np.int64) * n + np.asarray(node, np.int64)
    pos = np.searchsorted(keys, want)
    ok = (pos < len(keys)) & (keys[np.minimum(pos, len(keys) - 1)] == want)
    if not ok.all():
        i = np.nonzero(~ok)[0][0]
        raise FemnetError(f"loads: moment on fibre {int(np.asarray(fibre)[i])} at node "
                          f"{int(np.asarray(node)[i])}, which that fibre does not pass through")
    return rots[pos]


def prepare(problem):
    """What every solve of ``problem`` (linear or not) starts from.

    Checks the supports, holds one node of a periodic problem without
    translation supports and balances its net force (counter-force), compiles
    the frame model (:func:`~femnet.frame.response.compile_model`) and builds
    the problem's load case (:func:`problem_load`).  Returns ``(model, load,
    balance, notes)``: ``model`` the compiled problem with the held node
    fixed, ``balance`` whether the mean displacement is to be set to zero.
    """
    if problem.n_segments == 0:
        raise FemnetError("problem has no segments")
    notes = []
    problem = with_active_supports(problem)
    held = check_supports(problem)
    balance = problem.periodic and len(held) > 0
    work = _with_held(problem, held)
    force = balanced_force(problem, balance, notes)
    model = compile_model(work)
    if len(model.spins):
        check_spin_torque(problem, model.spins)
        notes.append(f"the spin of {len(model.spins)} straight fibre"
                     f"{'s' * (len(model.spins) > 1)} {_fmt(model.spins)} about their own axis "
                     "carries no force: removed")
    return model, problem_load(problem, model, force, notes), balance, notes


def with_active_supports(problem):
    """``problem`` with its active loads checked and the displacements of its
    contracting inclusions as supports (:mod:`femnet.problem.active`)."""
    check_active(problem)
    return with_inclusion_supports(problem)


def balanced_force(problem, balance, notes):
    """(n, dim) the problem's nodal forces, with ``balance`` (periodic, no
    supports) less their mean (the even counter-force, said in ``notes``)."""
    force = problem.force.copy()
    if balance:
        net_force = force.sum(axis=0)
        if np.any(net_force != 0):
            force -= net_force / problem.n_nodes
            notes.append(f"net applied force ({', '.join(f'{v:.6g}' for v in net_force)}) "
                         "balanced by an even counter-force on all nodes")
    return force


#: a spinning fibre's torque counts when above this times the largest applied moment
SPIN_TORQUE_TOL = 1e-10


def check_spin_torque(problem, spins):
    """Refuse moments with a torque about the axis of a fibre that spins freely
    (3D, ``spins`` (k,) from :func:`~femnet.frame.nullspace.remove_spins`): no
    equilibrium exists.  Forces and imposed displacements put no torque on a
    spin (it moves no translation and stores no energy), so the torque is
    ``sum M . t`` over the moments on the fibre, ``t`` its axis; it counts
    above :data:`SPIN_TORQUE_TOL` of the largest moment."""
    if not len(problem.moment_node):
        return
    _, _, axis = fibre_axes(problem)
    torque = np.bincount(problem.moment_fibre, (problem.moment_value *
                         axis[problem.moment_fibre]).sum(axis=1), minlength=len(axis))[spins]
    big = np.abs(torque) > SPIN_TORQUE_TOL * np.abs(problem.moment_value).max()
    if big.any():
        i = int(np.argmax(big))
        raise FemnetError(f"loads: the moments on fibre {int(spins[i])} have a torque "
                          f"{torque[i]:.6g} about its own axis, about which that straight fibre "
                          "spins freely between ball joints: no equilibrium (remove the torque, or "
                          "weld or clamp the fibre)")


def problem_load(problem, model, force, notes):
    """The :class:`~femnet.frame.loads.LoadCase` of ``problem`` on its compiled
    ``model``: nodal ``force`` (n, dim) and the problem's moments, imposed end
    displacements (:func:`imposed_end_displacements`), its motor dipoles
    (:func:`femnet.frame.loads.dipole_columns`) and its active forces (pairs,
    cells, inclusions pulling by force: :func:`femnet.problem.active.active_forces`,
    evaluated in the reference configuration, kept as ``LoadCase.active``)."""
    dofs, system = model.dofs, model.system
    active = active_forces(problem)
    if len(active):
        force = force + active.nodal(problem.points)
    f = np.zeros(dofs.n_dof)
    t = dofs.trans >= 0
    f[dofs.trans[t]] = force[t]
    if len(problem.moment_node):
        r = rotation_dof(problem, dofs, problem.moment_node, problem.moment_fibre)
        if np.any((r < 0).reshape(len(r), -1).all(axis=1)):
            notes.append("moments applied at clamped rotations are taken by the support")
        # (a component fixed against a spin drops out exactly: the moments put no torque on it)
        ok = r >= 0
        np.add.at(f, r[ok], problem.moment_value[ok])
    m, n = problem.n_segments, problem.n_nodes
    d0 = imposed_end_displacements(problem)
    rhs = f.copy()
    if d0.any():                                # (forces alone: nothing imposed to assemble)
        Kd0 = element_end_forces(system, np.vstack([d0, np.zeros((len(system.k) - m, d0.shape[1]))]))
        rhs -= scatter(system.edofs, Kd0, dofs.n_dof)
    idx, desc = np.arange(m), {"load": "problem"}
    if len(problem.dipole_node):
        drhs, elems, _, dd = dipole_columns(
            problem, dofs, problem.dipole_node, problem.dipole_fibre, problem.dipole_delta,
            system, directions=dipole_directions(problem))
        rhs = rhs + drhs.sum(axis=1)
        idx, d0 = np.concatenate([idx, elems]), np.vstack([d0, dd])
        desc["dipoles"] = len(problem.dipole_node)
    for key, count in (("pairs", len(problem.pair_force)), ("cells", len(problem.cell_force)),
                       ("inclusions", len(problem.inclusion_radius))):
        if count:
            desc[key] = count
    if problem.dim == 3:
        applied_m = np.zeros((n, 3))
        np.add.at(applied_m, problem.moment_node, problem.moment_value)
    else:
        applied_m = (np.bincount(problem.moment_node, problem.moment_value, minlength=n)
                     if len(problem.moment_node) else np.zeros(n))
    return LoadCase("problem", rhs, force, imposed=(idx, d0), description=desc,
                    moment=applied_m, prescribed=problem.prescribed, nodal=f,
                    active=active if len(active) else None)


def dipole_directions(problem):
    """(k, dim) unit tangents along which the problem's dipoles shift their
    fibre's image of the node: the fibre's mean unit tangent at the node (its
    direction, for a straight fibre)."""
    node, fib = problem.dipole_node, problem.dipole_fibre
    t = problem.segment_vectors()
    t = t / np.linalg.norm(t, axis=1)[:, None]
    on = (problem.filament[None, :] == fib[:, None]) & (problem.segments[None, :, :] ==
                                                       node[:, None, None]).any(axis=2)
    s = on.astype(float) @ t
    norm = np.linalg.norm(s, axis=1)
    if not np.all(norm > 0):
        i = int(np.argmin(norm))
        raise FemnetError(f"loads: dipole on fibre {int(fib[i])} at node {int(node[i])}, which that "
                          "fibre does not pass through (or turns back on itself there)")
    return s / norm[:, None]


def solve(model, solver=DEFAULT_SOLVER, check_energy=True, min_length=None, *, loads=None,
          midpoints=False, members=False):
    """Solve a problem under its own loads, or any model under ``loads``: the one
    public solve (``femnet.solve``).

    Without ``loads``, ``model`` is a :class:`~femnet.problem.model.Problem`;
    returns a :class:`~femnet.frame.solution.Solution` (member forces and
    reactions included; ``source`` is the problem).  ``min_length`` (default
    None: solve as given) contracts shorter segments first
    (:mod:`femnet.problem.contract`); the solution is mapped back to the
    problem's own nodes and segments and says so in ``notes``.  The problem is
    solved in its own units (:func:`problem_units`: lengths, moduli and loads
    divided by powers of two, which is exact), so a uniformly scaled problem
    gets the same verdict and the correspondingly scaled answer.

    With ``loads`` (a list of :class:`~femnet.frame.loads.LoadCase` or ``(name,
    options)``, e.g. ``[("monopole", {"angle": 90}), ("dipole", {})]``),
    ``model`` is a network, a problem or a compiled
    :class:`~femnet.frame.response.FrameModel`; returns one Solution per load,
    all from one factorization (:func:`femnet.frame.response.solve`:
    ``midpoints`` keeps explicit midpoint dofs, ``members`` adds member forces,
    rotations and reactions, ``check_energy`` the energies and their balance).

    ``solver`` is ``(name, options)`` for :func:`~femnet.frame.factorized.factorize`.
    Raises :class:`~femnet.errors.FloppyNetworkError` (naming what moves
    freely), :class:`~femnet.errors.IllConditionedError`, or
    :class:`~femnet.errors.FemnetError` where the answer (displacements,
    forces, energy) is beyond the range of double precision.
    """
    if loads is not None:
        if min_length:
            raise FemnetError(f"{arg('min_length')} contracts a problem solved under its own loads, "
                              f"not under {arg('loads')}")
        return solve_cases(model, loads, solver=solver, midpoints=midpoints, energies=check_energy,
                           members=members)
    if not isinstance(model, Problem):
        raise FemnetError(f"{arg('loads')}: a {type(model).__name__} has no loads of its own; give "
                          f"load cases, e.g. [(\"monopole\", {{}})]")
    if midpoints:
        raise FemnetError(f"{arg('midpoints')} applies to {arg('loads')}: a problem is solved as given")
    problem = model
    if min_length:
        small, node_map, kept = contract(problem, min_length)
        sol = solve(small, solver, check_energy)
        if small is problem:
            return sol
        return _expand(sol, problem, node_map, kept, min_length)
    units = problem_units(problem)
    sol = _solve(_in_units(problem, *units), solver, check_energy, units[0])
    return _from_units(sol, problem, *units)


def solve_variants(problem, variants, solver=DEFAULT_SOLVER):
    """Solutions (:class:`~femnet.frame.solution.Solution`, members included) of
    several load variants of ``problem`` with one factorization.

    ``variants`` are problems with the geometry, moduli, crosslinks and
    supports of ``problem`` (e.g. ``problem.with_loads(...)`` or
    :func:`femnet.problem.active.add_pairs`) that differ in their loads:
    forces, moments, support displacements, periodic strain, dipoles, pairs,
    cells and inclusions that pull by force (an inclusion that imposes
    displacements adds supports: refused).  Each is checked and post-processed
    as :func:`solve` does (energy balance, the periodic counter-force and zero
    mean displacement).  Solved in the problem's own units as given: a problem
    or variant whose scales are beyond ``2^(+-64)`` of 1 is refused (solve it
    alone with :func:`solve`).
    """
    for v in (problem, *variants):
        if problem_units(v) != (1.0, 1.0, 1.0):
            raise FemnetError("solve_variants: a problem far from unit scales (lengths, moduli or "
                              "loads beyond 2^(+-64) of 1): solve it with femnet.solve")
    model, _, balance, _ = prepare(problem)
    fix = with_active_supports(problem).fix
    loads, notes = [], []
    for k, v in enumerate(variants):
        vfix = with_active_supports(v).fix
        if vfix.shape != fix.shape or np.any(vfix != fix):
            raise FemnetError(f"variants[{k}]: its supports differ from the problem's")
        notes.append([])
        loads.append(problem_load(v, model, balanced_force(v, balance, notes[-1]), notes[-1]))
    sols = solve_cases(model, loads, solver=solver, members=True)
    for v, sol, note in zip(variants, sols, notes):
        sol.source = v
        sol.reaction = np.where(fix[:, :problem.dim], sol.reaction, 0.0)
        if balance:
            sol.displacement = sol.displacement - sol.displacement.mean(axis=0)
            note.append("mean node displacement set to zero (periodic, no supports)")
        sol.notes = note
    return sols


#: scales within 2^(+-UNIT_RANGE) of 1 are left as they are (such problems solve
#: unchanged, digit for digit); beyond, the problem is solved in its own units
UNIT_RANGE = 64


def _pow2(x, base=2):
    """The power of ``base`` (2 or 4) nearest to ``x > 0`` in the log; 1 for 0, a
    non-finite ``x`` or one within ``2^(+-UNIT_RANGE)``."""
    if not (math.isfinite(x) and x > 0) or abs(math.log2(x)) <= UNIT_RANGE:
        return 1.0
    k = round(math.log2(x) / math.log2(base)) * round(math.log2(base))
    return math.ldexp(1.0, max(min(k, 1023), -1074))


def problem_units(problem):
    """``(length, modulus, load)``: powers of two near the problem's own scales
    (of four for ``length`` and ``modulus``).

    ``length`` the median segment length, ``modulus`` the median fibre
    ``mu`` (a force), ``load`` the largest load in those units (forces /
    modulus, moments / (modulus length), prescribed displacements / length,
    strain x box / length); 1 where there is none or where the scale is
    within ``2^(+-UNIT_RANGE)`` (about 1e-19 .. 1e19) of 1, so problems in
    ordinary units are solved exactly as given, while lengths of 1e-150 or
    forces of 1e308 no longer overflow or underflow the element stiffnesses,
    residuals and energies.  Dividing by powers of two is exact.
    """
    with np.errstate(all="ignore"):
        # powers of four: the solver's scaling diag(K)^(-1/2) then scales exactly too
        ell = _pow2(float(np.median(problem.segment_lengths())), 4)
        tau = _pow2(float(np.median(problem.fibre_mu)), 4)
        fixed = problem.fix[:, :problem.dim]
        sizes = [np.abs(problem.force).max(initial=0.0) / tau,
                 np.abs(problem.moment_value).max(initial=0.0) / (tau * ell),
                 np.abs(np.where(fixed, problem.prescribed, 0.0)).max(initial=0.0) / ell,
                 np.abs(problem.dipole_delta).max(initial=0.0) / ell,
                 np.abs(problem.pair_force).max(initial=0.0) / tau,
                 np.abs(problem.cell_force).max(initial=0.0) / tau,
                 np.abs(np.where(problem.inclusion_imposed, problem.inclusion_value *
                                 problem.inclusion_radius / ell, problem.inclusion_value / tau)
                        ).max(initial=0.0)]
        if problem.strain is not None and problem.box is not None:
            sizes.append(np.abs(problem.strain).max() * np.abs(problem.box).max() / ell)
        load = _pow2(max(sizes))
    return ell, tau, load


def check_scales(problem):
    """Refuse, as :func:`solve` would, moduli whose ratios double precision cannot
    hold (``femnet problem`` calls it before writing a file)."""
    _in_units(problem, *problem_units(problem))


def _in_units(problem, ell, tau, load):
    """``problem`` with lengths, moduli and loads divided by ``ell``, ``tau``, ``load``."""
    from dataclasses import replace
    with np.errstate(all="ignore"):
        out = problem if (ell, tau, load) == (1.0, 1.0, 1.0) else replace(
            problem, points=problem.points / ell,
            box=None if problem.box is None else problem.box / ell,
            fibre_mu=problem.fibre_mu / tau, fibre_kappa=problem.fibre_kappa / tau / ell / ell,
            fibre_kappa_t=(None if problem.fibre_kappa_t is None else
                           problem.fibre_kappa_t / tau / ell / ell),
            k_theta=problem.k_theta / tau / ell, force=problem.force / tau / load,
            moment_value=problem.moment_value / tau / ell / load,
            prescribed=problem.prescribed / ell / load,
            dipole_delta=problem.dipole_delta / ell / load,
            pair_force=problem.pair_force / tau / load,
            cell_centre=problem.cell_centre / ell, cell_radius=problem.cell_radius / ell,
            cell_force=problem.cell_force / tau / load,
            inclusion_centre=problem.inclusion_centre / ell,
            inclusion_radius=problem.inclusion_radius / ell,
            inclusion_value=np.where(problem.inclusion_imposed, problem.inclusion_value / load,
                                     problem.inclusion_value / tau / load),
            strain=None if problem.strain is None else np.asarray(problem.strain) / load)
    _check_moduli(problem, out)
    return out


#: largest spring ``k_theta`` relative to the bending stiffness ``kappa / l`` at its node:
#: stiffer, its common rotation mode is softer than a certified solve resolves (1e14)
MAX_SPRING_RATIO = 1e12


def _check_moduli(problem, scaled):
    """Refuse moduli whose ratios double precision cannot hold: in the problem's
    units (``mu ~ 1``, lengths ~ 1) every ``mu``, ``kappa`` and (3D) ``kappa_t``
    must be a normal, finite number (``kappa / (mu l^2)`` of 1e-320 or 1e400
    is no stiffness a solve can use), and a spring ``k_theta`` at most
    :data:`MAX_SPRING_RATIO` times the ``kappa / l`` of its fibres there."""
    tiny = np.finfo(float).tiny
    moduli = [("kappa", problem.fibre_kappa, scaled.fibre_kappa),
              ("mu", problem.fibre_mu, scaled.fibre_mu)]
    if problem.fibre_kappa_t is not None:                   # 3D torsion moduli
        moduli.append(("kappa_t", problem.fibre_kappa_t, scaled.fibre_kappa_t))
    for key, orig, val in moduli:
        bad = ~(np.isfinite(val) & (val >= tiny))
        if bad.any():
            f = int(np.argmax(bad))
            what = "mu / median mu" if key == "mu" else f"{key} / (mu l^2)"
            raise FemnetError(f"fibres[{f}].{key}: {orig[f]:g} is beyond the range of double "
                              f"precision relative to the other moduli and the segment lengths "
                              f"({what} about {val[f]:.1e}, l the median segment length)")
    springs = (scaled.joint == SPRING) & (scaled.k_theta > 0)
    if springs.any():
        springs &= crosslink_nodes(scaled)
        with np.errstate(all="ignore"):
            bend = scaled.kappa / scaled.segment_lengths()         # kappa / l of each segment
            soft = np.full(scaled.n_nodes, np.inf)
            for end in scaled.segments.T:
                np.minimum.at(soft, end, bend)
            ratio = scaled.k_theta / soft
        bad = springs & ~(ratio <= MAX_SPRING_RATIO)
        if bad.any():
            i = int(np.argmax(bad))
            raise FemnetError(f"crosslinks: k_theta {problem.k_theta[i]:g} at node {i} is "
                              f"{ratio[i]:.1e} times the bending stiffness kappa / l of its fibres "
                              f"there (at most {MAX_SPRING_RATIO:g}): numerically welded; use a "
                              "welded crosslink")


#: the factors (in the order applied: no product of them under- or overflows) that take
#: each unit of :data:`~femnet.frame.solution.FIELDS` from a problem's own units back
UNIT_FACTORS = {"length": ("ell", "load"), "angle": ("load",), "force": ("tau", "load"),
                "moment": ("tau", "load", "ell"), "energy": ("tau", "ell", "load", "load")}


def _from_units(sol, problem, ell, tau, load):
    """The solution of ``_in_units(problem, ...)`` in the problem's own units;
    refuses an answer beyond the range of double precision (an energy that
    overflows or underflows, displacements that overflow)."""
    scale = dict(ell=ell, tau=tau, load=load)

    def back(a, unit):                              # one by one: no product under/overflows
        for f in UNIT_FACTORS[unit]:
            a = a * scale[f]
        return a
    with np.errstate(all="ignore"):
        e = back(sol.energy, "energy")
        in_range = math.isfinite(e) and (e >= np.finfo(float).tiny or sol.energy == 0)
        if not (in_range and np.all(np.isfinite(sol.displacement * ell * load))):
            size = sum(math.log10(v) for v in (sol.energy, tau, ell, load, load))
            raise FemnetError(f"the answer is beyond the range of double precision (energy about "
                              f"1e{size:.0f}); the problem is linear: scale the loads by a power of "
                              "ten and the answer back")
        if (ell, tau, load) == (1.0, 1.0, 1.0):
            return sol
        lc = replace(sol.load, force=back(sol.load.force, "force"),
                     active=None if sol.load.active is None else
                     sol.load.active.scaled(ell, tau * load))
        return sol.replace(load=lc, source=problem,
                           **{k: back(a, FIELD[k].unit) for k, a in sol.results.items()})


def _short_segments(problem, length_unit):
    """The pointer to ``min_length`` where ultra-short segments
    (below 1e-4 of the median) can make the stiffness numerically singular, else ''."""
    lengths = problem.segment_lengths()
    if not lengths.min() < 1e-4 * np.median(lengths):
        return ""
    return (f"ultra-short segments make it numerically singular (shortest "
            f"{lengths.min() * length_unit:.2e} vs median {np.median(lengths) * length_unit:.2e}: "
            f"try {arg('min_length')})")


def _hinged_hint(problem):
    """For a floppy problem whose crosslinks are all hinged: that welded or spring
    crosslinks (which carry moments) stop fibres turning about them."""
    xl = crosslink_nodes(problem)
    if not xl.any() or np.any(problem.joint[xl] != 0):
        return ""
    return ("; every crosslink is hinged (fibres turn freely about it): welded or spring crosslinks "
            "make such a network rigid (a problem file's \"crosslinks\": {\"kind\": \"welded\"})")


def _solve(problem, solver, check_energy, length_unit=1.0):
    """:func:`solve` of a problem in its own units (``length_unit``: the
    user's length of one unit, for the messages)."""
    model, load, balance, notes = prepare(problem)
    system = model.system
    try:
        fz = factorize(model, solver)
        x, info = fz.solve_columns(load.rhs)
    except FloppyNetworkError:
        hint = _short_segments(problem, length_unit)
        rho = singular_mode_quotient(system)       # where Cholesky broke down
        if rho >= MECHANISM_TOL:
            raise IllConditionedError(beyond_double(rho) + (f"; {hint}" if hint else "")) from None
        nodes, fibres = diagnose_mechanism(model.geometry, model.dofs, system)
        raise FloppyNetworkError(
            f"floppy: a zero-energy mechanism moves fibres {_fmt(fibres)} (nodes {_fmt(nodes)}); "
            f"support or crosslink them{f', or {hint}' if hint else ''}{_hinged_hint(problem)}") from None
    except IllConditionedError as exc:
        hint = _short_segments(problem, length_unit)
        if hint:
            raise IllConditionedError(f"{exc}; {hint}") from None
        raise
    (sol,) = fz.solutions([load], x, info, energies=check_energy, members=True)
    sol.source = problem
    # the node held against the translation null mode is no support: no reaction
    sol.reaction = np.where(with_active_supports(problem).fix[:, :problem.dim], sol.reaction, 0.0)
    if balance:
        sol.displacement = sol.displacement - sol.displacement.mean(axis=0)
        notes.append("mean node displacement set to zero (periodic, no supports)")
    sol.notes = notes
    return sol


def _expand(sol, problem, node_map, kept, min_length):
    """Map a contracted problem's solution back to the original problem (every
    field of :data:`~femnet.frame.solution.FIELDS` by where it lives)."""
    m = problem.n_segments
    out = {}
    for k, a in sol.results.items():
        f = FIELD[k]
        if f.on == "segment":
            out[k] = np.full((m,) + a.shape[1:], f.fill)
            out[k][kept] = a
        elif f.on == "node":
            out[k] = a[node_map] if f.merged == "share" else _first(a, node_map)
        else:                                       # spring pairs: the same fibres
            out[k] = a
    load = replace(sol.load, force=_first(sol.load.force, node_map))
    if load.active is not None:                 # node numbers of the contracted problem -> original
        rep = representatives(node_map)
        load.active = replace(load.active, pair_nodes=rep[load.active.pair_nodes],
                              radial_nodes=rep[load.active.radial_nodes])
    note = (f"{int((~kept).sum())} segments shorter than {min_length:g} contracted to rigid "
            "joints (their member forces are NaN; merged nodes share a displacement)")
    return sol.replace(load=load, source=problem, notes=sol.notes + [note], **out)


def _first(a, node_map):
    """Per original node: the merged node's value on its first original node, 0 elsewhere
    (forces and reactions of merged nodes act on one point; their sums are kept)."""
    out = np.zeros((len(node_map),) + a.shape[1:])
    out[representatives(node_map)] = a
    return out
