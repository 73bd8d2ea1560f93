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
                         **{f"err_{k}_pct": 100 * e for k, e in err.items()}))
    return rows
