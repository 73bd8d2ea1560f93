r"""The rigid backbone of a periodic network: hung clusters found and pruned.

Pruning dangling ends leaves every filament with two crosslinks, but a
random 3D rod network still holds rigid sub-clusters hung on the rest by a
single ball joint (they turn freely about it: three zero modes) or by joints
that all lie on one line (they turn about that line: one).  Strain loads
put no work into such a mechanism (the bulk code regularises it,
:mod:`femnet.bulk.tensor`), but a load that acts on the cluster's nodes --
the uniform counter-force of the periodic point force
(:mod:`femnet.greens.sources`) -- puts a torque on it and has no
equilibrium.  :func:`rigid_backbone` finds every mechanism numerically,
whatever its geometry, and removes it.

Finding the mechanisms
----------------------
The network is pinned and its spins removed as for the strain solves
(:func:`~femnet.bulk.tensor.bulk_dofs`) and ``K + eps diag(K)`` is
factored (``eps`` = :data:`~femnet.bulk.tensor.REG_EPS`).  Random load
columns (:data:`PROBES`, standard normal in the scaled dofs) excite every
null vector almost surely; one solve and :data:`REFINE` inverse-iteration
steps amplify the null components by ``eps^-3`` against ``lambda^-3`` for
the softest true mode (``lambda`` its scaled eigenvalue).  Each step is
computed as a correction, ``x <- x - (K + eps diag K)^{-1} K x`` with the
accurate element-form product ``K x`` (the same step in exact arithmetic),
so the roundoff of the ill-conditioned factor (``~1e-16 cond(K)``
relative, on every backbone dof) shrinks instead of staying.  The moving amplitude of a segment is
the largest of its nodes' translations (minus the median translation of the
cluster: the pinned node may sit on a hung cluster, which then drags the
backbone rigidly) and ``l_c`` times its end rotation vectors, relative to
the largest amplitude of its probe column, the largest over the columns.
Segments in a mechanism sit near 1, the resting backbone far below: the
threshold is the middle of the largest gap of the sorted ``log10``
amplitudes; that gap must exceed :data:`MIN_GAP` decades and the threshold
must stand :data:`MIN_REST` decades above the median segment (the backbone
at rest), or the network is refused (:class:`~femnet.errors.FemnetError`,
the gap named).  What the threshold leaves of a mechanism, the next round
finds.  The gaps are what limits the method.  With tie crosslinks
(:mod:`femnet.network.rods3d`: segment ends sit up to ``D/2`` off their node)
a hung cluster's zero mode is not a rigid rotation but a rotation mixed with
deformation, whose amplitudes span decades, and the roundoff floor is
``~1e-16 cond(K)``: at ``L/l_c = 5``, box 2.1, ``lambda/L = 0.2`` the first
gaps are 0.6 - 0.9 decades and one network in three has a later round with
none (refused); at ``lambda/L = 0.05`` (condition ``~1e15``) the first
round leaves a stiffness the solver cannot certify and the second finds no
gap (refused).  The search runs only when the stiffness fails the solver's factorization
checks (:func:`singular`: a zero pivot); a network that passes them has no
mechanism the solves could see, and the pruning stops there.  (The scaled
Rayleigh quotient cannot tell: a hung cluster's probe gives ``~7e-14``, the
softest elastic mode of the pruned network ``~3e-13`` at ``L/l_c = 6``,
``lambda/L = 0.05``.)

Pruning
-------
Every filament whose segments all move in a mechanism is removed (the joints it was hung
on stay, on their other filaments); dangling segments (an end node of degree
one) are then removed repeatedly, as the generators prune, nodes no segment
uses are dropped, and the search runs again on what is left, until no
mechanism remains (spins aside).  A hung cluster stores no energy under any
load that leaves it alone, so the elastic tensor of the backbone is that of
the network (to the solve error).
"""

from dataclasses import dataclass, field, replace

import numpy as np

from femnet.errors import FemnetError, FloppyNetworkError, IllConditionedError
from femnet.frame.factorized import REG_EPS, factorize, shifted_factor
from femnet.frame.graph import component_labels, strip_dangling
from femnet.frame.response import compile_model

#: decades the moving amplitudes must stand above the next ones (the largest gap)
MIN_GAP = 0.3
#: decades the threshold must stand above the median segment (the resting backbone)
MIN_REST = 2.0
#: random probe columns (a null vector with a small projection on one is large on another)
PROBES = 3
#: inverse-iteration steps of the probe
REFINE = 2
#: most rounds of search and prune
MAX_ROUNDS = 20


@dataclass
class BackboneReport:
    """What :func:`rigid_backbone` removed.

    ``rounds`` searches that found a mechanism; ``gaps`` (rounds,) the
    amplitude gap of each, in decades; ``removed_filaments``,
    ``removed_segments``, ``removed_nodes`` totals (dangling ends included).
    """

    rounds: int = 0
    gaps: list = field(default_factory=list)
    removed_filaments: int = 0
    removed_segments: int = 0
    removed_nodes: int = 0
    #: the :class:`~femnet.frame.factorized.Factorization` that certified the
    #: backbone (its pinned, spin-free model, :func:`pinned_system`), for the
    #: solves that follow (the elastic tensor, the sources: one factorization)
    system: object = field(default=None, repr=False, compare=False)

    def summary(self):
        """One line for logs and result files."""
        if not self.rounds:
            return "rigid backbone: no mechanism, network unchanged"
        gaps = ", ".join(f"{g:.1f}" for g in self.gaps)
        return (f"rigid backbone: {self.removed_filaments} filaments, {self.removed_segments} segments, "
                f"{self.removed_nodes} nodes of hung clusters removed in {self.rounds} rounds "
                f"(amplitude gaps {gaps} decades)")


def pinned_system(net):
    """The pinned, spin-free :class:`~femnet.frame.response.FrameModel` of
    ``net``: ``compile_model(net, hold_clusters=True)``, the bulk dofs."""
    return compile_model(net, hold_clusters=True)


def mechanism_segments(net, rng=None, solver="cholmod", system=None):
    """``(moving (m,) bool, gap (decades))`` of a periodic ``net`` whose
    stiffness is singular (:func:`singular`); ``system`` its
    :func:`pinned_system`, built here if None.

    ``moving`` marks the segments that move in some zero mode of the pinned,
    spin-free stiffness (module docstring).  ``rng`` the probe's Generator (default seed 0: the
    answer does not depend on it).  Raises :class:`FemnetError` when the
    amplitudes show no gap of :data:`MIN_GAP` decades.
    """
    rng = np.random.default_rng(0) if rng is None else rng
    model = pinned_system(net) if system is None else system
    dofs, K = model.dofs, model.system
    diag = np.maximum(K.diagonal(), 1e-300)
    s = np.sqrt(diag)
    factor = shifted_factor(K, REG_EPS * diag, (solver, {}))      # in the order of K's own factor
    x = factor.solve(s[:, None] * rng.standard_normal((dofs.n_dof, PROBES)))[0]
    for _ in range(REFINE):                                      # inverse iteration, as a correction
        x = x - factor.solve(K @ x)[0]
    u = np.where(dofs.trans[..., None] >= 0, x[np.maximum(dofs.trans, 0)], 0.0)    # (n, 3, PROBES)
    label = component_labels(net.n_nodes, *net.segments.T)
    for c in np.unique(label):                                   # clusters (few), not nodes
        on = label == c
        u[on] -= np.median(u[on], axis=0)
    node = np.linalg.norm(u, axis=1)                                               # (n, PROBES)
    amp = np.maximum(node[net.segments[:, 0]], node[net.segments[:, 1]])          # (m, PROBES)
    w = dofs.end_width
    for end in (0, 1):                                           # rotation vectors at segment ends
        r = dofs.elem[:, end * w + dofs.dim:(end + 1) * w]
        rot = np.where(r[..., None] >= 0, x[np.maximum(r, 0)], 0.0)
        amp = np.maximum(amp, np.linalg.norm(rot, axis=1) * net.l_c)
    amp = np.max(amp / amp.max(axis=0), axis=1)                  # each probe relative to its largest
    la = np.log10(np.maximum(amp, 1e-300))
    ls = np.sort(la)
    steps = np.diff(ls)
    k = int(np.argmax(steps))
    gap = float(steps[k])
    cut = 0.5 * (ls[k] + ls[k + 1])
    if gap < MIN_GAP or np.median(la) > cut - MIN_REST:
        raise FemnetError(f"mechanism search: the stiffness is singular but the segment amplitudes of its "
                          f"near-null vectors show no gap of {MIN_GAP:g} decades (largest {gap:.1f}) "
                          f"{MIN_REST:g} decades above the median (at {np.median(la) - cut:.1f})")
    return la > cut, gap


def singular(net, solver="cholmod", rng=None, system=None):
    """True when the pinned, spin-free stiffness of ``net``
    (:func:`pinned_system`, built here if ``system`` is None) fails the
    solver's checks on the factorization and on the solve of one random
    column (``rng``, default seed 0): a zero pivot, or a solve that cannot
    be certified (a mechanism, or a contrast the solver cannot handle)."""
    return certified_solver(net, solver, rng, system) is None


def certified_solver(net, solver="cholmod", rng=None, system=None):
    """The solver of the pinned, spin-free stiffness of ``net`` (as
    :func:`singular`) where it passes the factorization's checks and
    certifies one random column, else None."""
    rng = np.random.default_rng(0) if rng is None else rng
    model = pinned_system(net) if system is None else system
    K = model.system
    try:
        fz = factorize(model, (solver, {}))
        fz.solve_columns(np.sqrt(K.diagonal())[:, None] * rng.standard_normal((model.dofs.n_dof, 1)))
    except (FloppyNetworkError, IllConditionedError):
        return None
    return fz


def strip(net, drop_segments):
    """``net`` less the segments ``drop_segments`` (m,) bool, then its dangling
    segments (an end node on no other segment), repeatedly; nodes and
    filaments left without a segment are dropped and the rest renumbered.
    Returns ``(network, kept segments (m,) bool, kept nodes (n,) bool)``."""
    n = net.n_nodes
    keep = strip_dangling(n, *net.segments.T, ~np.asarray(drop_segments, bool))
    nodes = np.zeros(n, bool)
    nodes[net.segments[keep].ravel()] = True
    new = np.cumsum(nodes) - 1
    fils, fil = np.unique(net.filament[keep], return_inverse=True)
    values = dict(points=net.points[nodes], segments=new[net.segments[keep]],
                  filament=fil.astype(np.int64), boundary=net.boundary[nodes],
                  filament_angle=net.filament_angle[fils], shift=net.shift[keep])
    for name in ("filament_tangent",):
        if getattr(net, name, None) is not None:
            values[name] = getattr(net, name)[fils]
    if getattr(net, "end_offset", None) is not None:
        values["end_offset"] = net.end_offset[keep]
    return replace(net, **values), keep, nodes


def rigid_backbone(net, rng=None, solver="cholmod"):
    """``(backbone, BackboneReport)``: ``net`` less every cluster that moves in a
    zero mode (module docstring); ``net`` itself when it has none.  The
    report's ``system`` holds the backbone's certified factor.

    ``net`` a periodic 3D (or 2D) network dataclass
    (:class:`~femnet.network.model3d.Network3D`).  Raises :class:`FemnetError`
    when a round finds no amplitude gap, when nothing would be left, or when
    :data:`MAX_ROUNDS` rounds do not remove every mechanism.
    """
    rng = np.random.default_rng(0) if rng is None else rng
    report = BackboneReport()
    for _ in range(MAX_ROUNDS):
        system = pinned_system(net)                  # one assembly per round, for both
        factor = certified_solver(net, solver, rng, system)
        if factor is not None:
            report.system = factor
            return net, report
        moving, gap = mechanism_segments(net, rng, solver, system)
        nf = int(net.filament.max()) + 1
        hit = (np.bincount(net.filament[moving], minlength=nf)
               == np.bincount(net.filament, minlength=nf))               # every segment moves
        if not hit.any():
            raise FemnetError("rigid backbone: the moving segments cover no whole filament")
        pruned, kept, nodes = strip(net, hit[net.filament])
        if not len(pruned.segments):
            raise FemnetError("rigid backbone: every filament moves in a mechanism (floppy network)")
        report.rounds += 1
        report.gaps.append(gap)
        report.removed_filaments += nf - (int(pruned.filament.max()) + 1)
        report.removed_segments += int((~kept).sum())
        report.removed_nodes += int((~nodes).sum())
        net = pruned
    raise FemnetError(f"rigid backbone: mechanisms remain after {MAX_ROUNDS} rounds of pruning")
