r"""The 3D point-force response per shell, against the continuum, with jackknife errors.

From the accumulators of a ``femnet greens --dim 3`` file
(:mod:`femnet.ensemble.grid3d`), per radial shell and load (``par``,
``perp``), summed over the ``cos theta`` bins (every node of the shell):

``proj``    ``sum u . uc / sum |uc|^2``: the network field projected on the
            periodic continuum field of the networks' own G and nu (1: the
            continuum's amplitude);
``rel``     ``sqrt(sum |u - uc|^2 / sum |uc|^2)``: the relative L2 size of
            the non-continuum part;
``a_l``     Legendre modes of ``u_r`` in ``cos theta``:
            ``a_l = (2l+1)/2 int u_r P_l d(cos theta)`` from the cell means,
            scaled by ``4 pi G r`` (Kelvin: ``a_1 = 1``, the others 0 --
            the 3D analogue of the 2D Fourier modes), with ``ac_l`` those of
            the continuum at the same nodes.

Errors: the batch jackknife of :mod:`femnet.ensemble.analysis` (network
``i`` in batch ``i % B``), so they are errors over networks.
:func:`decay_fit` fits ``rel ~ A r^p`` over the far shells.
"""

import numpy as np
from numpy.polynomial import legendre

from femnet.analysis.fits import jackknife_se
from femnet.ensemble.grid3d import SCALAR_FIELDS3, SHELL_FIELDS
from femnet.errors import FemnetError

F = {k: i for i, k in enumerate(SHELL_FIELDS)}
S = {k: i for i, k in enumerate(SCALAR_FIELDS3)}
L_MAX = 2


def _field(rep, name):
    return rep[..., F[name]]


def moduli_means(ens):
    """``{G, nu, K, aniso: (mean, se over networks)}`` of the used networks."""
    sc = ens.store.scalars.sum(axis=0)
    n = sc[S["networks"]]
    out = {}
    for k in ("G", "nu", "K", "aniso"):
        out[k] = (sc[S[k]] / n, np.nan)
    for k in ("G", "nu"):
        var = sc[S[f"{k}_sq"]] / n - (sc[S[k]] / n) ** 2
        out[k] = (sc[S[k]] / n, float(np.sqrt(max(var, 0.0) / max(n - 1, 1))))
    return out


def shells(ens):
    """dict column -> (nr,) values (``_se`` the jackknife errors): ``r``, and per
    load ``par``/``perp`` ``proj``, ``rel``, ``a_l``, ``ac_l`` (module docstring)."""
    if ens.problem != "greens3d":
        raise FemnetError(f"{ens.path} is not a 3D greens file (problem greens3d)")
    if ens.n_ok == 0:
        raise FemnetError(f"{ens.path} holds no successful network yet")
    rep = ens.replicates("shell")                                        # (J, nr, nt, F)
    sc = ens.replicates("scalars")
    with np.errstate(invalid="ignore", divide="ignore"):           # a batch that held every network
        G = sc[:, S["G"]] / sc[:, S["networks"]]                         # (J,)
    r = ens.grid.r_centres()
    c = ens.grid.cos_centres()
    dc = 2.0 / ens.grid.nt
    out = {"r": r}
    for load, count in (("par", "count"), ("perp", "count_perp")):
        tot = rep.sum(axis=2)                                            # (J, nr, F)
        with np.errstate(invalid="ignore", divide="ignore"):
            vals = {"proj": _field(tot, f"{load}_u_dot_uc") / _field(tot, f"{load}_uc_sq"),
                    "rel": np.sqrt(_field(tot, f"{load}_diff_sq") / _field(tot, f"{load}_uc_sq"))}
            n = _field(rep, count)
            mean = _field(rep, f"{load}_ur") / n
            cmean = _field(rep, f"{load}_uc_r") / n
        for l in range(L_MAX + 1):
            P = legendre.legval(c, np.eye(L_MAX + 1)[l])
            w = (2 * l + 1) / 2 * dc * 4 * np.pi * G[:, None] * r[None]
            vals[f"a_{l}"] = w * np.sum(mean * P, axis=-1)
            vals[f"ac_{l}"] = w * np.sum(cmean * P, axis=-1)
        for k, v in vals.items():
            out[f"{load}_{k}"] = v[0]
            out[f"{load}_{k}_se"] = jackknife_se(v)
    return out


def decay_fit(table, load="par", r_min=None):
    """``(p, A)`` of ``rel ~ A r^p`` fitted (least squares in logs) over the shells
    ``r >= r_min`` (default the outer half, ``r >= R/2``) with a finite ``rel``."""
    r, rel = table["r"], table[f"{load}_rel"]
    r_min = 0.5 * r.max() if r_min is None else r_min
    sel = (r >= r_min) & np.isfinite(rel) & (rel > 0)
    if sel.sum() < 2:
        return np.nan, np.nan
    p, lnA = np.polyfit(np.log(r[sel]), np.log(rel[sel]), 1)
    return float(p), float(np.exp(lnA))
