"""Ensembles of bulk runs: one periodic network per seed, its tensor and moduli (2D or 3D).

2D networks come from :func:`femnet.network.periodic.make_periodic_network`
(columns :data:`COLUMNS`); 3D (``dim=3``) from
:func:`femnet.network.rods3d.make_rod_network` (random rods, capture
crosslinks; columns :data:`COLUMNS3`: the isotropic projection ``G, K, E,
nu`` of the 6 x 6 tensor and of the network's own affine tensor, the
stretching fraction under the three shears together, the anisotropy).

Network ``i`` of an ensemble with base seed ``s`` uses seed ``s + i``, so any
row can be reproduced alone (``femnet bulk --seed s+i -n 1``).

Each run returns a :class:`BulkResult` whose ``status`` is ``ok``,
``regularized`` (the solver's probe found a (near-)zero mode, e.g. a rigid
sub-cluster hinged at one crosslink; solved regularised and refined against
the true stiffness, the moduli are valid, see :mod:`femnet.bulk.tensor`),
``ill-conditioned`` (a check failed: no moduli), ``floppy`` (a mechanism carries a
macroscopic strain) or ``no-spanning-cluster`` (no cluster wraps the box:
below the percolation threshold).  The last two have no moduli (nan) and
are excluded from the means, and counted.
"""

from dataclasses import dataclass, field

import numpy as np

from femnet.bulk.moduli import moduli
from femnet.bulk.tensor import elastic_tensor
from femnet.solvers.auto import AUTO_SOLVER
from femnet.errors import FemnetError, IllConditionedError, NoSpanningClusterError

COLUMNS = ("seed", "G", "Y", "nu", "B", "G_aff", "Y_aff", "nu_aff", "sfrac_shear")
COLUMNS3 = ("seed", "G", "K", "E", "nu", "G_aff", "K_aff", "nu_aff", "sfrac_shear", "aniso")


def columns(dim=2):
    """Table columns of a ``dim``-dimensional ensemble."""
    return COLUMNS if dim == 2 else COLUMNS3
VALID = ("ok", "regularized")


@dataclass
class BulkResult:
    seed: int
    status: str
    values: dict = field(default_factory=dict)     #: COLUMNS (except seed) + extras
    C: np.ndarray | None = None
    C_aff: np.ndarray | None = None
    n_nodes: int = 0
    n_segments: int = 0
    l_c: float = np.nan
    reason: str = ""

    @property
    def valid(self):
        return self.status in VALID


def _nan_values(dim=2):
    return {k: np.nan for k in columns(dim)[1:]}


#: bulk default contraction threshold, in units of l_c (the disc uses 1e-3).
#: Contracting short segments moves their neighbours' ends and kinks
#: filaments, which breaks the exact affine bound in the stiff-bending limit
#: (measured: lambda/L = 0.01, L/l_c = 29.1, box 3, seed 1: C_66 0.7 % above
#: affine with 1e-3); no contraction at all leaves segments ~1e-7 long that
#: make 3 of 20 networks at lambda/L = 0.191 ill-conditioned.  1e-4 passes both.
BULK_MIN_SEGMENT = 1e-4


def make_network(L_over_lc, box, seed, dim=2, **kw):
    """One periodic network: 2D sticks (:func:`~femnet.network.periodic.make_periodic_network`)
    or, ``dim=3``, random rods (:func:`femnet.network.rods3d.make_rod_network`; ``capture``
    accepted there only); ``kw`` passed on."""
    if dim == 2:
        from femnet.network.periodic import make_periodic_network
        if kw.pop("capture", None) is not None:
            raise FemnetError("a capture distance applies to 3D rods only")
        return make_periodic_network(L_over_lc, box, seed, **kw)
    if dim != 3:
        raise FemnetError(f"dimension must be 2 or 3 (got {dim})")
    try:
        from femnet.network.rods3d import make_rod_network
    except ImportError:
        raise FemnetError("3D bulk ensembles need the 3D rod generator (femnet.network.rods3d), "
                          "not in this build") from None
    kw["wrap"] = {"both": "all"}.get(kw.get("wrap", "all"), kw.get("wrap", "all"))
    return make_rod_network(L_over_lc, box, seed, **kw)


def bulk_run(L_over_lc, box, seed, l_b=None, lam=None, L=1.0, mu=1.0, min_segment=BULK_MIN_SEGMENT,
             wrap="both", solver=AUTO_SOLVER, dim=2, capture=None):
    """Generate one periodic network (2D, or 3D rods with ``dim=3``) and measure its bulk moduli.

    ``wrap="both"`` means wrap-both-ways in 2D and winding rank 3 (``"all"``) in 3D.
    """
    kw = {"min_segment": BULK_MIN_SEGMENT if min_segment is None else min_segment}
    if capture is not None:
        kw["capture"] = capture
    try:
        net = make_network(L_over_lc, box, seed, dim, l_b=l_b, lam=lam, L=L, mu=mu, wrap=wrap, **kw)
    except NoSpanningClusterError as exc:
        return BulkResult(int(seed), "no-spanning-cluster", _nan_values(dim), reason=str(exc))
    return _measure(net, seed, solver)


def make_lattice(kind, cells, seed, a=1.0, mu=1.0, l_b=1.0, p=1.0, crosslinks="hinged", wrap="both"):
    """A simple-cubic (``kind="sc"``) or FCC lattice of ``cells`` per side
    (:mod:`femnet.network.lattice3d`), bonds kept with probability ``p`` (draw
    ``seed``), every site ``crosslinks`` (``"hinged"`` | ``"welded"``)."""
    from femnet.network.lattice3d import fcc, simple_cubic
    if kind not in ("sc", "fcc"):
        raise FemnetError(f"lattice must be 'sc' or 'fcc' (got {kind!r})")
    net = (simple_cubic if kind == "sc" else fcc)(cells, a=a, mu=mu, l_b=l_b, p=p, seed=seed,
                                                  wrap={"both": "all"}.get(wrap, wrap))
    net.crosslinks = crosslinks
    return net


def lattice_run(kind, cells, seed, a=1.0, mu=1.0, l_b=1.0, p=1.0, crosslinks="hinged", wrap="both",
                solver=AUTO_SOLVER):
    """The moduli of :func:`make_lattice`'s lattice."""
    try:
        net = make_lattice(kind, cells, seed, a=a, mu=mu, l_b=l_b, p=p, crosslinks=crosslinks, wrap=wrap)
    except NoSpanningClusterError as exc:
        return BulkResult(int(seed), "no-spanning-cluster", _nan_values(3), reason=str(exc))
    return _measure(net, seed, solver)


def bulk_ensemble(L_over_lc, box, n, seed, progress=None, **kw):
    """``n`` runs with seeds ``seed, seed+1, ...``; returns a list of :class:`BulkResult`."""
    return _ensemble(lambda s: bulk_run(L_over_lc, box, s, **kw), n, seed, progress)


def lattice_ensemble(kind, cells, n, seed, progress=None, **kw):
    """:func:`lattice_run` with seeds ``seed, seed+1, ...`` (the bond draws); a list of
    :class:`BulkResult`."""
    return _ensemble(lambda s: lattice_run(kind, cells, s, **kw), n, seed, progress)


def _ensemble(run, n, seed, progress):
    if n < 1:
        raise FemnetError(f"ensemble size must be >= 1 (got {n})")
    out = []
    for i in range(n):
        out.append(run(seed + i))
        if progress:
            progress(out[-1])
    return out


def summarize(results, keys=None):
    """Means, standard errors and counts over the valid runs.

    Returns ``dict(mean={k: ...}, sem={k: ...}, n_valid, n_total, status={...})``.
    Ratios ``G/G_aff``, ``Y/Y_aff`` per network are included as ``G_rel``, ``Y_rel``.
    """
    good = [r for r in results if r.valid]
    dim = 3 if results and "K" in results[0].values else 2
    if keys is None:
        keys = (list(COLUMNS[1:]) + ["Y_y", "nu_y", "B_aff", "G_rel", "Y_rel"] if dim == 2 else
                list(COLUMNS3[1:]) + ["E_aff", "sfrac_xx", "twist_shear", "G_rel", "K_rel"])
    mean, sem = {}, {}
    for k in keys:
        if k == "G_rel":
            x = np.array([r.values["G"] / r.values["G_aff"] for r in good])
        elif k == "Y_rel":
            x = np.array([r.values["Y"] / r.values["Y_aff"] for r in good])
        elif k == "K_rel":
            x = np.array([r.values["K"] / r.values["K_aff"] for r in good])
        else:
            x = np.array([r.values.get(k, np.nan) for r in good], dtype=float)
        mean[k] = float(np.mean(x)) if len(x) else np.nan
        sem[k] = float(np.std(x, ddof=1) / np.sqrt(len(x))) if len(x) > 1 else np.nan
    status = {}
    for r in results:
        status[r.status] = status.get(r.status, 0) + 1
    if good:
        Cm = np.mean([r.C for r in good], axis=0)
        Cs = (np.std([r.C for r in good], axis=0, ddof=1) / np.sqrt(len(good))
              if len(good) > 1 else np.full_like(Cm, np.nan))
    else:
        n = 3 if dim == 2 else 6
        Cm = Cs = np.full((n, n), np.nan)
    return dict(mean=mean, sem=sem, n_valid=len(good), n_total=len(results), status=status,
                C_mean=Cm, C_sem=Cs)


def bulk_lambda_scan(L_over_lc, box, n, seed, lams, L=1.0, mu=1.0,
                     min_segment=BULK_MIN_SEGMENT, wrap="both", solver=AUTO_SOLVER, dim=2,
                     capture=None):
    """Same ``n`` geometries (seeds ``seed + i``) at several ``lambda`` (absolute lengths).

    The bending length for each ``lambda`` follows from the *requested*
    ``l_c = L / L_over_lc``: ``l_b = l_c (l_c/lambda)^3``.  Returns
    ``{lam: [BulkResult, ...]}``.  ``dim=3``: random rods (``capture`` their
    capture distance, default of :mod:`femnet.network.rods3d`).
    """
    l_c = L / L_over_lc
    out = {float(lam): [] for lam in lams}
    kw = {} if capture is None else {"capture": capture}
    for i in range(n):
        s = seed + i
        try:
            net0 = make_network(L_over_lc, box, s, dim, lam=float(lams[0]), L=L, mu=mu,
                                min_segment=min_segment, wrap=wrap, **kw)
        except NoSpanningClusterError as exc:
            for lam in out:
                out[lam].append(BulkResult(int(s), "no-spanning-cluster", _nan_values(dim),
                                           reason=str(exc)))
            continue
        for lam in out:
            net = net0.with_stiffness(l_c * (l_c / lam) ** 3)
            out[lam].append(_measure(net, s, solver))
    return out


def _measure(net, seed, solver):
    dim = np.shape(net.points)[1]
    try:
        sol = elastic_tensor(net, solver=solver)
    except IllConditionedError as exc:
        return BulkResult(int(seed), "ill-conditioned", _nan_values(dim), n_nodes=net.n_nodes,
                          n_segments=net.n_segments, l_c=net.l_c, reason=str(exc))
    m, ma = moduli(sol.C), moduli(sol.C_aff)
    if dim == 2:
        vals = dict(G=m["G"], Y=m["Y"], nu=m["nu"], B=m["B"], G_aff=ma["G"], Y_aff=ma["Y"],
                    nu_aff=ma["nu"], sfrac_shear=float(sol.sfrac[2]),
                    Y_y=m["Y_y"], nu_y=m["nu_y"], Y_y_aff=ma["Y_y"], nu_y_aff=ma["nu_y"],
                    B_aff=ma["B"], sfrac_xx=float(sol.sfrac[0]), sfrac_yy=float(sol.sfrac[1]))
    else:
        sh = slice(3, 6)
        vals = dict(G=m["G"], K=m["K"], E=m["E"], nu=m["nu"], G_aff=ma["G"], K_aff=ma["K"],
                    nu_aff=ma["nu"], sfrac_shear=sol.sfrac_shear, aniso=m["aniso"], E_aff=ma["E"],
                    Y_x=m["Y_x"], nu_xy=m["nu_xy"], sfrac_xx=float(sol.sfrac[0]),
                    twist_shear=float(np.sum(sol.twist[sh]) / np.sum(sol.total[sh])),
                    n_spins=sol.n_spins)
    res = BulkResult(int(seed), sol.status, vals, sol.C, sol.C_aff, net.n_nodes,
                     net.n_segments, net.l_c)
    if not res.valid:
        res.values = {**_nan_values(dim), **{k: v for k, v in vals.items() if k.endswith("_aff")}}
        res.reason = "a mechanism carries a macroscopic strain (zero eigenvalue of C)"
    return res
