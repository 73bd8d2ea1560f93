"""``femnet continuum``: clamped-disc FE modes vs verified and printed closed forms."""

from __future__ import annotations

import sys

from femnet.cli.common import finite_float, positive_float, positive_int


def add_parser(subparsers):
    """Register the ``continuum`` subcommand and return its parser."""
    p = subparsers.add_parser(
        "continuum",
        help="clamped elastic disc: FE modes vs verified and printed Appendix formulas")
    p.add_argument("--nu", type=finite_float, default=0.5, help="2D Poisson ratio lambda/(2mu+lambda), in (-1, 1)")
    p.add_argument("--mu", type=positive_float, default=1.0, help="shear modulus (mu_aff/mu = 1 in the output)")
    p.add_argument("--R", type=positive_float, default=1.0, help="disc radius")
    p.add_argument("--load", choices=("monopole", "dipole", "quadrupole"), default="monopole",
                   help="monopole: g modes; dipole (= quadrupole, the averaged dipole field): h modes")
    p.add_argument("--nr", type=positive_int, default=20, help="number of radii in (0, R)")
    p.add_argument("--rings", type=positive_int, default=48, help="mesh rings (refinement level)")
    p.add_argument("--csv", action="store_true", help="comma-separated output with a header line")
    return p


def compute(nu=0.5, mu=1.0, R=1.0, load="monopole", nr=20, rings=48):
    """Table of modes: returns ``(columns, rows ndarray, info dict)``."""
    import numpy as np

    from femnet.analysis.modes import fit_amplitude
    from femnet.continuum import greens as gr
    from femnet.continuum.fem import fe_modes, solve_disc
    from femnet.errors import FemnetError

    from femnet.cli.common import check_memory
    gr.check_params(nu, R, mu)
    for name, v in (("--R", R), ("--mu", mu)):
        # the mesh Jacobians scale as R^2, the stiffness as mu: keep both representable
        if not 1e-50 <= v <= 1e50:
            raise FemnetError(f"argument {name}: expected a value in [1e-50, 1e50], got {v:g}")
    if nr < 1:
        raise FemnetError(f"--nr must be positive, got {nr}")
    if rings < 2:
        raise FemnetError(f"--rings must be at least 2, got {rings}")
    # graded mesh: about pi rings^2 / 2 vertices, quadratic vector elements -> ~4 pi rings^2
    # dofs; the table holds nr rows of up to 13 columns (and temporaries of the fits)
    check_memory(4 * np.pi * rings ** 2, "cholmod", extra_bytes=8.0 * 13 * 4 * nr,
                 what=f"a continuum disc with --rings {rings} and --nr {nr}",
                 ways=["a smaller --rings or --nr"])
    # radii in (0, R): skip the innermost load region, stay inside the polygon
    r = R * np.linspace(0.05, 0.95, nr)
    if load == "monopole":
        fit = fe_modes(solve_disc(nu, mu, R, "monopole", n_rings=rings), r)
        ex = gr.verified_g_modes(r, R, nu, mu)
        pr = gr.printed_g_modes(r, R, nu, mu)
        cols = ["r", "g_r_0_fe", "g_f_0_fe", "g_r_0_exact", "g_f_0_exact",
                "g_r_0_printed", "g_f_0_printed"]
        # fe_modes multiplies by mu (mu_aff = 1); closed forms carry mu_aff/mu -> times mu
        rows = np.column_stack([r, fit.column("g_r", 0), fit.column("g_f", 0),
                                ex[0] * mu, ex[1] * mu, pr[0] * mu, pr[1] * mu])
        return cols, rows, {}
    fit = fe_modes(solve_disc(nu, mu, R, "quadrupole", n_rings=rings), r)
    keys = ["h_r_0", "h_r_2", "h_n_0", "h_n_2"]
    fe = np.column_stack([fit.column(k[:3], int(k[-1])) for k in keys])
    ex = gr.verified_h_modes(r, R, nu, mu)
    ex = np.column_stack([ex[k] * mu for k in keys])
    pr = gr.printed_h_modes(r, R, nu, mu)
    pr = np.column_stack([pr[k] * mu for k in keys])
    # the multipole magnitude is unknown in the paper: fit it, as the paper does
    a_pr, _ = fit_amplitude(pr, fe)
    a_ex, _ = fit_amplitude(ex, fe)
    cols = ["r"] + [f"{k}_{s}" for s in ("fe", "exact", "printed") for k in keys]
    rows = np.column_stack([r, fe, a_ex * ex, a_pr * pr])
    return cols, rows, {"amplitude_exact": a_ex, "amplitude_printed": a_pr}


def run(args) -> int:
    """Print the table (CSV with ``--csv``)."""
    cols, rows, info = compute(args.nu, args.mu, args.R, args.load, args.nr, args.rings)
    if args.csv:
        print(",".join(cols))
        for row in rows:
            print(",".join(f"{v:.10g}" for v in row))
    else:
        print("  ".join(f"{c:>14s}" for c in cols))
        for row in rows:
            print("  ".join(f"{v:14.6g}" for v in row))
    for k, v in info.items():
        print(f"# fitted {k} = {v:.6g}", file=sys.stderr)
    return 0
