"""``femnet view``: draw a solution or VTU file with pyvista (off-screen without a display)."""

from femnet.cli.common import check_outputs, nonnegative_float


#: the flags of the library's arguments (:meth:`femnet.errors.FemnetError.worded`)
FLAGS = {"field": "--field", "scale": "--scale", "screenshot": "--screenshot"}


def add_parser(sub):
    from femnet.plot.view import FIELDS
    p = sub.add_parser(
        "view", help="draw a solution .npz or .vtu, deformed and coloured (pyvista)",
        description="Draw a solution written by 'femnet solve' (.npz, or .vtu with --vtu) "
                    "deformed by --scale and coloured by a field; interactive when a display "
                    "exists, otherwise (or with --screenshot) rendered off-screen to a PNG.  "
                    "Needs pyvista (pip install 'femnet[view]').")
    p.add_argument("file", help="solution .npz or .vtu")
    p.add_argument("--field", choices=FIELDS, default="displacement",
                   help="colour by |u| (default), axial force, stretching, bending or (3D) twist energy")
    p.add_argument("--scale", type=nonnegative_float, default=None,
                   help="displacement magnification (default: largest |u| = 5%% of the size)")
    p.add_argument("--screenshot", metavar="PNG",
                   help="write this picture off-screen instead of opening a window "
                        "(without a display the default is FILE_FIELD.png)")
    return p


def run(args):
    import os

    from femnet.errors import FemnetError
    try:
        import pyvista  # noqa: F401
    except ImportError:
        raise FemnetError("femnet view needs pyvista: pip install 'femnet[view]'") from None
    from femnet.plot.view import check_picture_name, has_display, render
    if args.screenshot is None and not has_display():
        args.screenshot = os.path.splitext(os.path.basename(args.file))[0] + f"_{args.field}.png"
    check_outputs([("--screenshot", args.screenshot)], [("FILE", args.file)])
    if args.screenshot is not None:
        check_picture_name(args.screenshot)
    out = render(args.file, args.field, args.scale, args.screenshot)
    if out["screenshot"]:
        print(f"{args.file}: {out['field']}, displacements x {out['scale']:.3g} "
              f"-> {out['screenshot']}")
    return 0
