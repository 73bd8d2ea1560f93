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

The perpendicular force in the azimuth ``phi`` about ``f`` from ``n``
(:func:`azimuthal_cells`, :func:`azimuthal`; files with the ``azimuth``
dataset, :mod:`femnet.ensemble.grid3d`): per cell, the least-squares fit
``u_q ~ a_0 + a_c cos 2 phi + a_s sin 2 phi`` of every spherical component
(network and continuum) from the node sums (exact for any node
distribution), and per shell the ``m = 2`` modes of ``u_r``:

``b_l``     ``l = 2, 3``: the coefficient ``c_l`` of
            ``P_l^2(cos theta) cos 2 phi`` in ``u_r``, fitted by least squares
            over the ``cos theta`` bins to the cells' ``a_c``, scaled by
            ``4 pi G r sqrt(3 (l+2)! / (2 (2l+1) (l-2)!))`` so that the term's
            RMS over the sphere is ``b_l / sqrt(3)`` over ``4 pi G r``, as the
            axisymmetric term's is ``a_1 / sqrt(3)``: ``b_l / a_1`` is the ratio
            of the two RMS (``P_3^2 = 15 x (1 - x^2)``, ``P_2^2 = 3 (1 - x^2)``);
            ``bc_l`` the continuum's at the same nodes, ``bs_3`` the same of the
            ``sin 2 phi`` part.  An isotropic continuum has none; for a rod
            along ``n`` only ``b_3`` (and higher odd ``l``) survive on average:
            ``b_2`` vanishes since ``u_r`` is odd in ``cos theta`` (reflection
            through the plane normal to ``f`` reverses the force) and ``bs_3``
            by the mirror plane of ``n`` and ``f`` (both checks).
``uf_t``    the displacement along the force, ``u_f = u . f``: the mean over
            the shell's ``cos theta`` bins (equal solid angles) of its cells'
            fitted ``phi`` mean (``t = 0``), ``cos 2 phi`` (``c2``) and
            ``sin 2 phi`` (``s2``) coefficients, scaled by ``4 pi G r``, so that
            on the shell ``u_f ~ (uf_0 + uf_c2 cos 2 phi) / (4 pi G r)``
            (Kelvin, unbounded: ``uf_0 = (10/3 - 4 nu) / (4 (1 - nu))``, 0.78
            at ``nu = 1/4``, ``uf_c2 = 0``); ``uf_c2 > 0``: the nodes along the
            rod move more along ``f`` than those beside it.  ``ucf_0``,
            ``ucf_c2`` the continuum's; ``uf_s2`` vanishes by the mirror plane.
            ``u_f`` has an ``m = 2`` part wherever ``u_r`` or ``u_theta`` has
            one, also in the plane normal to ``f``, where ``u_r``'s vanishes.
            (Scaled, not divided by ``uf_0``: the shell mean of the periodic,
            mean-free field passes through 0 near the half box.)  The
            ``_eq`` columns: the same over the bins centred within
            ``|cos theta| <=`` :data:`EQ_BAND` (the band ``|cos theta| <= 1/4``
            for ``nt`` a multiple of 8), the plane normal to ``f`` where the
            rod's ``cos 2 phi`` part is largest.

Errors: the batch jackknife of :mod:`femnet.ensemble.analysis` (network
``i`` in batch ``i % B``), so they are errors over networks.
:func:`decay_fit` fits ``rel ~ A r^p`` over the far shells.
"""

import numpy as np
from numpy.polynomial import legendre

from femnet.analysis.fits import jackknife_se
from femnet.ensemble.grid3d import AZIMUTH_FIELDS, SCALAR_FIELDS3, SHELL_FIELDS
from femnet.errors import FemnetError

F = {k: i for i, k in enumerate(SHELL_FIELDS)}
S = {k: i for i, k in enumerate(SCALAR_FIELDS3)}
L_MAX = 2
A = {k: i for i, k in enumerate(AZIMUTH_FIELDS)}
#: spherical components of the perpendicular force's field, network then continuum
COMPONENTS = ("ur", "ut", "up", "uc_r", "uc_t", "uc_p", "uf", "uc_f")
#: components whose ``m = 0`` sums are in ``azimuth`` (the others': ``shell``)
OWN_M0 = ("uf", "uc_f")
#: the ``m = 2`` modes of ``u_r`` fitted per shell (:func:`azimuthal`)
L_AZ = (2, 3)
#: the equatorial band of the ``_eq`` columns: cos theta bins centred within ``|cos theta| <= EQ_BAND``
EQ_BAND = 0.25
#: a cell's Gram matrix is singular below this ratio of its extreme eigenvalues
GRAM_RTOL = 1e-9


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


def _G(ens):
    sc = ens.replicates("scalars")
    with np.errstate(invalid="ignore", divide="ignore"):
        return sc[:, S["G"]] / sc[:, S["networks"]]                       # (J,)


def _check(ens):
    if ens.problem != "greens3d":
        raise FemnetError(f"{ens.path} is not a 3D greens file (problem greens3d)")
    if ens.n_ok == 0:
        raise FemnetError(f"{ens.path} holds no successful network yet")


def azimuthal_absent(ens):
    """Why ``ens`` has no azimuthal part (a one-line str), or None if it has."""
    if "azimuth" in getattr(ens.store, "absent", ()):
        return (f"{ens.path}: no azimuthal part (dataset 'azimuth' absent: the file was written "
                "before it was added)")
    return None


def phi_fit(shell, az):
    """Per-cell least-squares ``a_0 + a_c cos 2 phi + a_s sin 2 phi`` of every
    :data:`COMPONENTS` entry from the sums ``shell`` (..., NSHELL) and ``az``
    (..., NAZIMUTH): (..., 8, 3), NaN in cells whose Gram matrix is singular
    (relative :data:`GRAM_RTOL`; e.g. fewer than three nodes off the axis)."""
    N = shell[..., F["count_perp"]]
    g = [az[..., A[k]] for k in ("n_c2", "n_s2", "n_c2c2", "n_c2s2", "n_s2s2")]
    gram = np.stack([np.stack([N, g[0], g[1]], -1), np.stack([g[0], g[2], g[3]], -1),
                     np.stack([g[1], g[3], g[4]], -1)], -2)                 # (..., 3, 3)
    m0 = {q: (az[..., A[f"perp_{q}"]] if q in OWN_M0 else shell[..., F[f"perp_{q}"]]) for q in COMPONENTS}
    rhs = np.stack([np.stack([m0[q], az[..., A[f"perp_{q}_c2"]], az[..., A[f"perp_{q}_s2"]]], -1)
                    for q in COMPONENTS], -1)                                   # (..., 3, 8)
    ev = np.linalg.eigvalsh(gram)
    ok = ev[..., 0] > GRAM_RTOL * np.maximum(ev[..., -1], 1e-300)
    gram[~ok] = np.eye(3)
    coef = np.linalg.solve(gram, rhs)                                      # (..., 3, 6)
    coef[~ok] = np.nan
    return np.swapaxes(coef, -1, -2)


def azimuthal_cells(ens):
    """Per cell (nr, nt) the fit of :func:`phi_fit` scaled by ``4 pi G r`` (Kelvin:
    ``ur_0 = cos theta``): dict ``"{q}_{t}"`` for ``q`` in :data:`COMPONENTS`,
    ``t`` in ``0, c2, s2``, with ``_se`` the jackknife errors, plus ``r`` (nr,)
    and ``cos`` (nt,) the bin centres; None for a file without the azimuthal part."""
    coef = _cell_coefs(ens)
    if coef is None:
        return None
    out = {"r": ens.grid.r_centres(), "cos": ens.grid.cos_centres()}
    for k, q in enumerate(COMPONENTS):
        for j, t in enumerate(("0", "c2", "s2")):
            out[f"{q}_{t}"] = coef[0, ..., k, j]
            out[f"{q}_{t}_se"] = jackknife_se(coef[..., k, j])
    return out


def _cell_coefs(ens):
    """(J, nr, nt, 8, 3) replicated :func:`phi_fit` times ``4 pi G r``, or None."""
    _check(ens)
    if azimuthal_absent(ens):
        return None
    r = ens.grid.r_centres()
    with np.errstate(invalid="ignore", divide="ignore"):
        coef = phi_fit(ens.replicates("shell"), ens.replicates("azimuth"))
    return coef * (4 * np.pi * _G(ens)[:, None, None, None, None] * r[None, :, None, None, None])


def assoc2(l, x):
    """``P_l^2(x)`` for ``l = 2, 3``."""
    return {2: 3.0 * (1 - x * x), 3: 15.0 * x * (1 - x * x)}[l]


def rms_norm(l):
    """``sqrt(3 (l+2)! / (2 (2l+1) (l-2)!))``: ``b_l`` of :func:`azimuthal` in units of ``a_1``."""
    from math import factorial
    return float(np.sqrt(3 * factorial(l + 2) / (2 * (2 * l + 1) * factorial(l - 2))))


def azimuthal(ens):
    """dict column -> (nr,) (``_se`` jackknife errors): ``r`` and ``perp_b_l``,
    ``perp_bc_l`` (``l`` in :data:`L_AZ`), ``perp_bs_3``, ``perp_uf_0``,
    ``perp_uf_c2``, ``perp_uf_s2``, ``perp_ucf_0``, ``perp_ucf_c2`` and the same with
    ``_eq`` (module docstring);
    None for a file without the azimuthal part (:func:`azimuthal_absent`)."""
    coef = _cell_coefs(ens)                                                           # (J, nr, nt, 8, 3)
    if coef is None:
        return None
    c = ens.grid.cos_centres()
    D = np.column_stack([assoc2(l, c) for l in L_AZ])                                # (nt, 2)
    P = np.linalg.pinv(D)                                                             # (2, nt)
    iur, iuc = COMPONENTS.index("ur"), COMPONENTS.index("uc_r")
    out = {"r": ens.grid.r_centres()}
    vals = {}
    for k, l in enumerate(L_AZ):
        vals[f"b_{l}"] = rms_norm(l) * np.einsum("t,jrt->jr", P[k], coef[..., iur, 1])
        vals[f"bc_{l}"] = rms_norm(l) * np.einsum("t,jrt->jr", P[k], coef[..., iuc, 1])
    vals["bs_3"] = rms_norm(3) * np.einsum("t,jrt->jr", P[L_AZ.index(3)], coef[..., iur, 2])
    iuf, iucf = COMPONENTS.index("uf"), COMPONENTS.index("uc_f")
    eq = np.abs(c) <= EQ_BAND + 1e-12
    for band, sel in (("", slice(None)), ("_eq", eq)):
        for j, t in enumerate(("0", "c2", "s2")):
            vals[f"uf_{t}{band}"] = coef[..., sel, iuf, j].mean(axis=-1)
            if t != "s2":
                vals[f"ucf_{t}{band}"] = coef[..., sel, iucf, j].mean(axis=-1)
    for k, v in vals.items():
        out[f"perp_{k}"] = v[0]
        out[f"perp_{k}_se"] = jackknife_se(v)
    return out
