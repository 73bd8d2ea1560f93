"""``femnet modes``: angular modes, energy density and decay lengths of a results file."""

import sys

from femnet.cli.common import nonnegative_float


def add_parser(sub):
    p = sub.add_parser(
        "modes", help="mode amplitudes, energy density and decay lengths of a results file",
        description="Fit the paper's angular modes g^(r,n,f)_m and h^(r,n)_m per radial bin "
                    "(with batch-jackknife standard errors), the energy density rho_E and the "
                    "stretching fraction, and the decay lengths of the non-continuum modes, of a "
                    "femnet ensemble or femnet greens file; a femnet greens --dim 3 file: its "
                    "(r, cos theta) shell table beside the continuum (docs/3d.md); a femnet active "
                    "file: its table of A per load kind.  Standard errors need two networks or more.")
    p.add_argument("results", help="HDF5 file written by femnet ensemble, femnet greens (2D or --dim 3) "
                   "or femnet active")
    fmt = p.add_mutually_exclusive_group()
    fmt.add_argument("--csv", action="store_true",
                     help="comma-separated table on stdout (# n_done=N, header, one row per bin)")
    fmt.add_argument("--json", action="store_true", help="everything as JSON on stdout")
    p.add_argument("--r-min", type=nonnegative_float, default=None,
                   help="inner end of the decay-length fit window (default lambda); xi_sys is the "
                        "largest change of xi over the windows [2 r_min, r_max] and [r_min, 2 r_max / 3]")
    p.add_argument("--r-max", type=nonnegative_float, default=None,
                   help="outer end of the decay-length fit window (default R - lambda; W/4 for a greens file)")
    return p


def json_number(x):
    """A float for JSON (which has no NaN or infinity): finite as is, NaN (no value: no
    fit, no data) as null, an infinity (e.g. a decay length spread without bound) as the
    string ``"inf"`` or ``"-inf"``."""
    x = float(x)
    if x != x:
        return None
    return x if abs(x) != float("inf") else ("inf" if x > 0 else "-inf")


def _pm(se, spec, sign="±"):
    """``sign`` and ``se`` formatted by ``spec``, or as many blanks where ``se`` is NaN (one network)."""
    text = f"{sign}{se:{spec}}"
    return text if se == se else " " * len(text)


def _csv(ens, out):
    from femnet.ensemble.analysis import CSV_FIELDS
    cols = ens.table()
    names = ["r"] + [x for f in CSV_FIELDS for x in (f, f + "_se")]
    out.write(f"# n_done={ens.n_done}\n")
    out.write(",".join(names) + "\n")
    for k in range(len(cols["r"])):
        out.write(",".join(f"{cols[c][k]:.10g}" for c in names) + "\n")


def _json(ens, args, out):
    import json

    import numpy as np
    cols = ens.table()
    s = ens.summary()
    s["decay_lengths"] = ens.decay_lengths(r_min=args.r_min, r_max=args.r_max)
    s["bins"] = {k: v.tolist() for k, v in cols.items()}

    def clean(o):
        if isinstance(o, dict):
            return {k: clean(v) for k, v in o.items()}
        if isinstance(o, (list, tuple)):
            return [clean(v) for v in o]
        if isinstance(o, (float, np.floating)):
            return json_number(o)
        if isinstance(o, np.integer):
            return int(o)
        return o
    json.dump(clean(s), out, indent=1)
    out.write("\n")


def _shells3d(ens, args):
    """A 3D greens file: its shell table (:mod:`femnet.greens.shells3d`) as text, CSV or JSON.

    Files with the azimuthal moments add the perpendicular force's ``m = 2``
    modes (:func:`~femnet.greens.shells3d.azimuthal`): a second text table,
    columns appended after the others in CSV, ``azimuthal`` and
    ``azimuthal_cells`` in JSON; for a file without them one line says so
    (text; stderr with --csv; ``azimuthal_absent`` in JSON)."""
    import json

    import numpy as np

    from femnet.cli.common import refuse_unused
    from femnet.greens.shells3d import azimuthal, azimuthal_absent, azimuthal_cells, decay_fit, moduli_means, shells
    refuse_unused(args, "does not apply to a 3D greens file (its decay fit runs from --r-min, default R/2, to R)",
                  True, r_max="--r-max")
    t = shells(ens)
    az, why = azimuthal(ens), azimuthal_absent(ens)
    fits = {load: decay_fit(t, load, args.r_min) for load in ("par", "perp")}
    mod = moduli_means(ens)
    names = list(t)
    out = sys.stdout
    if args.json:
        def num(v):
            if isinstance(v, np.ndarray):
                return [num(x) for x in v]
            return json_number(v)
        cells = azimuthal_cells(ens) if az is not None else None
        json.dump(dict(path=ens.path, params=ens.params, n_done=ens.n_done, n_ok=ens.n_ok,
                       failures=ens.failures, moduli={k: [num(a), num(b)] for k, (a, b) in mod.items()},
                       decay={k: dict(power=num(p), amplitude=num(A)) for k, (p, A) in fits.items()},
                       bins={k: [num(x) for x in v] for k, v in t.items()},
                       azimuthal=None if az is None else {k: num(v) for k, v in az.items()},
                       azimuthal_cells=None if cells is None else {k: num(v) for k, v in cells.items()},
                       azimuthal_absent=why), out, indent=1)
        out.write("\n")
    elif args.csv:
        extra = [] if az is None else [k for k in az if k != "r"]
        out.write(f"# n_done={ens.n_done}\n" + ",".join(names + extra) + "\n")
        for k in range(len(t["r"])):
            out.write(",".join([f"{t[c][k]:.10g}" for c in names] + [f"{az[c][k]:.10g}" for c in extra]) + "\n")
        if why:
            sys.stderr.write(why + "\n")
    else:
        G, nu = mod["G"], mod["nu"]
        G_se, nu_se = (_pm(x[1], ".2g", " +- ").rstrip() for x in (G, nu))
        out.write(f"{ens.path}: {ens.label()}, {ens.n_ok} of {ens.n_done} networks, "
                  f"{int(ens.store.scalars[:, 1].sum())} sources; G = {G[0]:.4g}{G_se}, "
                  f"nu = {nu[0]:.4g}{nu_se}\n")
        if ens.n_ok < 2:
            out.write(f"{ens.n_ok} network: no standard errors (the jackknife over networks needs two)\n")
        out.write("     r   proj_par         rel_par          a1_par (Kelvin 1)  proj_perp        rel_perp\n")
        for k, r in enumerate(t["r"]):
            out.write(f"{r:6.3f}  " + "  ".join(
                f"{t[c][k]:7.3f}{_pm(t[c + '_se'][k], '5.3f', ' +- ')}"
                for c in ("par_proj", "par_rel", "par_a_1", "perp_proj", "perp_rel")) + "\n")
        for load, (p, A) in fits.items():
            out.write(f"non-continuum part |u - uc| / |uc| ~ {A:.3g} r^{p:.2f} ({load}, outer shells)\n")
        if az is None:
            out.write(why + "\n")
        else:
            out.write("perpendicular force, azimuth phi about f from n: m = 2 modes of u_r in units of a_1 "
                      "(b_3: P_3^2 cos 2phi; b_2, bs_3 vanish by symmetry; bc: the continuum's)\n")
            out.write("     r   a1_perp          b3_perp          bc3_perp         b2_perp          bs3_perp\n")
            cols = [(t, "perp_a_1"), (az, "perp_b_3"), (az, "perp_bc_3"), (az, "perp_b_2"), (az, "perp_bs_3")]
            for k, r in enumerate(t["r"]):
                out.write(f"{r:6.3f}  " + "  ".join(f"{d[c][k]:7.3f}{_pm(d[c + '_se'][k], '5.3f', ' +- ')}"
                                                    for d, c in cols) + "\n")
            out.write("displacement along the force, 4 pi G r u.f ~ uf_0 + uf_c2 cos 2phi (shell means; Kelvin "
                      "uf_0 = (10/3 - 4 nu) / (4 (1 - nu)), uf_c2 = 0; uf_s2 vanishes by symmetry; ucf: the "
                      "continuum's)\n")
            out.write("     r   uf0_perp         ucf0_perp        uf_c2_perp       ucf_c2_perp      uf_s2_perp\n")
            for band, what in (("", "shell means"), ("_eq", "the equatorial band |cos theta| <= 1/4")):
                if band:
                    out.write(f"the same over {what}:\n")
                cols = [f"perp_{q}{band}" for q in ("uf_0", "ucf_0", "uf_c2", "ucf_c2", "uf_s2")]
                for k, r in enumerate(t["r"]):
                    out.write(f"{r:6.3f}  " + "  ".join(f"{az[c][k]:7.3f}{_pm(az[c + '_se'][k], '5.3f', ' +- ')}"
                                                        for c in cols) + "\n")
    out.flush()
    return 0


def _text(ens, args, out):
    from femnet.ensemble.analysis import CSV_FIELDS
    cols = ens.table()
    p = ens.params
    fails = {k: v for k, v in ens.failures.items() if v}
    out.write(f"{ens.path}: {ens.label()}, n_done={ens.n_done}, used={ens.n_ok}"
              + (f", excluded {fails}" if fails else "") + "\n")
    out.write(f"lambda={ens.lam:.4g}  l_c={ens.l_c:.4g}  mu_aff={ens.mu_aff:.5g}  "
              f"seed={p['seed']}\n")
    if ens.n_ok < 2:
        out.write(f"{ens.n_ok} network: no standard errors (the jackknife over networks needs two)\n")
    out.write("\n")
    groups = [CSV_FIELDS[:9], CSV_FIELDS[9:15] + ("resid_g", "resid_h"), CSV_FIELDS[15:]]
    for g in groups:
        out.write(f"{'r':>6}" + "".join(f"{n:>20}" for n in g) + "\n")
        for k in range(len(cols["r"])):
            out.write(f"{cols['r'][k]:6.3f}" + "".join(
                f"{cols[n][k]:>11.4g}{_pm(cols[n + '_se'][k], '<8.2g')}" for n in g) + "\n")
        out.write("\n")
    dl = ens.decay_lengths(r_min=args.r_min, r_max=args.r_max)
    first = next(iter(dl.values()))
    out.write("decay lengths, fit of A exp(-r/xi) over "
              f"[{first['r_min']:.3g}, {first['r_max']:.3g}] (± jackknife; sys: largest change over "
              + ", ".join(f"[{a:.3g}, {b:.3g}]" for a, b in first["windows"][1:]) + "):\n")
    for name, d in dl.items():
        xi, se, sys_ = d["xi_over_lambda"], d["xi_over_lambda_se"], d["xi_over_lambda_sys"]
        if xi != xi:
            out.write(f"  {name:6s} xi/lambda: no fit ({d['n_bins']} bins at least 2 standard errors "
                      f"from zero; 3 needed)\n")
            continue
        failed = "".join(f"; no fit over [{a:.3g}, {b:.3g}]" for a, b in d["failed_windows"])
        out.write(f"  {name:6s} xi/lambda = {xi:.3g}" + (f" ± {se:.2g}" if se == se else "")
                  + (f" ± {sys_:.2g} sys" if sys_ == sys_ else "") + f"  ({d['n_bins']} bins{failed})\n")
    aff = ens.affine_check()
    G_in, G_disc = (f"{aff[k][0]:.5g}{_pm(aff[k][1], '.2g', ' ± ').rstrip()}" for k in ("G_in", "G_disc"))
    out.write(f"affine shear modulus: formula {ens.mu_aff:.5g}; networks (r < R/2) {G_in}; "
              f"whole disc {G_disc}\n")


def run(args):
    from femnet.ensemble.analysis import Ensemble
    from femnet.errors import FemnetError
    from femnet.cli.common import refuse_unused
    from femnet.active.store import is_active_file
    if is_active_file(args.results):                 # femnet active: its ensemble table
        from femnet.cli.active import modes
        return modes(args)
    refuse_unused(args, "applies only to the text and --json outputs (the decay-length fit)",
                  args.csv, r_min="--r-min", r_max="--r-max")
    if args.r_min is not None and args.r_max is not None and not args.r_min < args.r_max:
        raise FemnetError(f"argument --r-min: expected a value below --r-max, got "
                          f"{args.r_min:g} >= {args.r_max:g}")
    ens = Ensemble.load(args.results)
    if ens.n_ok == 0:
        raise FemnetError(f"{args.results} holds no successful network yet")
    if ens.problem == "greens3d":
        return _shells3d(ens, args)
    r = ens.table()["r"]
    for opt, value, outside in (("--r-min", args.r_min, lambda v: v > r.max()),
                                ("--r-max", args.r_max, lambda v: v < r.min())):
        if value is not None and outside(value):
            raise FemnetError(f"argument {opt}: {value:g} leaves no radial bin of {args.results} "
                              f"in the fit window (bins at r = {r.min():.3g} .. {r.max():.3g})")
    try:
        if args.csv:
            _csv(ens, sys.stdout)
        elif args.json:
            _json(ens, args, sys.stdout)
        else:
            _text(ens, args, sys.stdout)
        sys.stdout.flush()
    except BrokenPipeError:   # e.g. piped into head
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return 0
