"""``femnet bench nonlinear``: elements per segment of the shear curves, run time against error.

One periodic network (the ``femnet shear`` networks: :mod:`femnet.nonlinear.shear`)
sheared along a geometric strain grid with a fixed number of corotational
elements per segment (:mod:`femnet.nonlinear.segments`) and with ``auto``;
every reported quantity of the curve against the curve with ``reference``
elements per segment, as the largest relative error over the strains
(:func:`curve_errors`), beside the CPU time of the curve.
"""

import time

import numpy as np

from femnet.errors import FemnetError

#: quantities of a shear curve compared (:data:`femnet.nonlinear.shear.FIELDS` less the
#: image-force check of the stress)
QUANTITIES = ("stress", "modulus", "normal_stress", "energy", "sfrac")


def relative_differences(values, reference, strain):
    """(quantity -> (steps,)) signed relative differences of each of
    :data:`QUANTITIES` of ``values`` against ``reference`` (dicts of
    per-strain arrays) at the strains ``> 0``.

    The normal stress changes sign along a curve (it vanishes at one strain), so
    its difference is relative to ``max(|N_ref|, 0.1 gamma |stress_ref|)``: its own
    size, or a tenth of the second-order scale ``gamma * stress`` it grows with.
    """
    g = np.asarray(strain)[1:]
    out = {}
    for k in QUANTITIES:
        a, b = np.asarray(values[k])[1:], np.asarray(reference[k])[1:]
        scale = np.abs(b)
        if k == "normal_stress":
            scale = np.maximum(scale, 0.1 * g * np.abs(np.asarray(reference["stress"])[1:]))
        out[k] = (a - b) / scale
    return out


def curve_errors(values, reference, strain):
    """Largest :func:`relative_differences` (absolute) over the strains ``> 0``."""
    return {k: float(np.max(np.abs(d))) for k, d in relative_differences(values, reference, strain).items()}


def nonlinear(L_over_lc=12.0, lam=0.191, box=2.1, seed=1, strain_max=0.3, steps=12,
              counts=(1, 2, 3, 4, 6, "auto"), reference=8):
    """Rows ``segment_elements, n_dof, cpu_s, cpu_vs_1`` and the error of each of
    :data:`QUANTITIES` (percent) against ``reference`` elements per segment."""
    from femnet.nonlinear.shear import shear_run, strain_steps
    strains = strain_steps(strain_max, steps, "log", strain_max / 300)

    def curve(K):
        t0 = time.process_time()
        r = shear_run(L_over_lc, (box, box), seed, strains, lam=lam, segment_elements=K)
        if not r.valid:
            raise FemnetError(f"bench nonlinear: the curve with {K} elements per segment failed: {r.reason}")
        return r, time.process_time() - t0

    ref, t_ref = curve(reference)
    runs = {K: curve(K) for K in counts}
    t1 = runs[1][1] if 1 in runs else np.nan
    rows = []
    for K, (r, t) in list(runs.items()) + [(reference, (ref, t_ref))]:
        err = curve_errors(r.values, ref.values, strains)
        rows.append(dict(segment_elements=str(K), n_dof=r.n_dof, cpu_s=t, cpu_vs_1=t / t1,
                         checks_pct=100 * r.check_seconds / r.seconds,
                         **{f"err_{k}_pct": 100 * e for k, e in err.items()}))
    return rows


#: the points of docs/nonlinear.md's study: ``(L/l_c, lambda/L, box)``, cheapest first
STUDY = ((15, 0.089, 2.5), (15, 0.191, 2.5), (20, 0.089, 2.2), (20, 0.191, 2.2), (15, 0.412, 2.5),
         (29.1, 0.089, 2.2), (20, 0.412, 2.2), (29.1, 0.191, 2.2), (29.1, 0.412, 2.2))


def study(points=STUDY, seed=1, strain_max=0.3, steps=12):
    """The speed of ``auto`` against the one-element curve at every point of the study
    (12 geometric steps from 1e-3 to 0.3, one network each), back to back: rows with the
    dofs, CPU seconds and Newton iterations of both curves, their ratio, and the share
    of ``auto``'s wall time its stability checks took (every converged state of the
    minimisation shown to be a minimum), then a row with the median ratio."""
    from femnet.nonlinear.shear import shear_run, strain_steps
    strains = strain_steps(strain_max, steps, "log", strain_max / 300)
    rows = []
    for L_over_lc, lam, box in points:
        got = {}
        for K in (1, "auto"):
            t0 = time.process_time()
            r = shear_run(L_over_lc, (box, box), seed, strains, lam=lam, segment_elements=K)
            if not r.valid:
                raise FemnetError(f"bench nonlinear: the curve at L/l_c {L_over_lc}, lambda/L {lam} with "
                                  f"{K} elements per segment failed: {r.reason}")
            got[K] = (r, time.process_time() - t0)
        (r1, t1), (ra, ta) = got[1], got["auto"]
        rows.append(dict(L_over_lc=L_over_lc, lambda_over_L=lam, box=box, dofs_1=r1.n_dof, dofs_auto=ra.n_dof,
                         cpu_1_s=t1, cpu_auto_s=ta, newton_1=int(np.sum(r1.iterations)),
                         newton_auto=int(np.sum(ra.iterations)), auto_vs_1=ta / t1,
                         checks_pct=100 * ra.check_seconds / ra.seconds))
    rows.append(dict(L_over_lc="median", auto_vs_1=float(np.median([r["auto_vs_1"] for r in rows])),
                     checks_pct=float(np.median([r["checks_pct"] for r in rows]))))
    return rows
