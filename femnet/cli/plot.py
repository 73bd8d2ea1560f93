"""``femnet plot``: the paper's figures from one or several ensemble results files."""


def add_parser(sub):
    p = sub.add_parser(
        "plot", help="paper figures (1-16) from ensemble results files",
        description="Write PNGs of the paper's figures from ensemble results; several files "
                    "are overlaid (e.g. several L/l_c or lambda).  3D greens files "
                    "(femnet greens --dim 3) give their shell figures instead: projection on the "
                    "continuum, the P_1 mode against the continuum's, the non-continuum part.  "
                    "Needs matplotlib (pip install 'femnet[plot]').")
    p.add_argument("results", nargs="+", help="HDF5 files written by femnet ensemble (or "
                   "femnet active: A per load kind, overlaid, and its distribution)")
    p.add_argument("-o", "--outdir", required=True, help="output folder")
    p.add_argument("--no-single", action="store_true",
                   help="skip Fig. 1 (it regenerates and solves network 0)")
    return p


def run(args):
    from femnet.cli.common import check_output
    from femnet.errors import FemnetError
    check_output(args.outdir, "-o", directory=True)
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise FemnetError("femnet plot needs matplotlib: pip install 'femnet[plot]'") from None
    from femnet.active.store import is_active_file
    active = [is_active_file(p) for p in args.results]
    if any(active):                                  # femnet active files: their own figures
        if not all(active):
            raise FemnetError("femnet plot overlays files of one kind: femnet active files go in "
                              "a call of their own")
        from femnet.cli.active import plot
        return plot(args)
    from femnet.ensemble.analysis import Ensemble
    from femnet.plot.ensemble import all_figures
    from femnet.plot.greens3d import all_figures3d
    ens = [Ensemble.load(p) for p in args.results]
    three = [e.problem == "greens3d" for e in ens]
    if any(three) and not all(three):
        raise FemnetError("femnet plot overlays files of one kind: 3D greens files (shell figures) "
                          "and 2D files (the paper's figures) go in separate calls")
    for e in ens:
        if e.n_ok == 0:
            raise FemnetError(f"{e.path} holds no successful network yet")
    paths = all_figures3d(ens, args.outdir) if all(three) else \
        all_figures(ens, args.outdir, single=not args.no_single)
    for path in paths:
        print(path)
    return 0
