"""A user's fibre network: fibre CSV -> problem file -> solve -> VTU -> picture.

Polydisperse straight fibres and a few wavy polylines (as traced from an
image) are written as a fibre CSV (``fibre,x,y`` rows), turned into a
problem with every crossing a welded crosslink (``femnet problem``), clamped
along the bottom edge and sheared by a prescribed displacement of the top
edge nodes, solved (``femnet solve``), written as VTU and drawn with pyvista,
segments coloured by their axial force (tension red, compression blue).

    python examples/09_user_network.py -o out/user
"""

import argparse
import json
import os
import subprocess
import sys


def write_fibres(path, n, W, seed):
    """Random polydisperse fibres (lengths 0.5-1.5) and wavy polylines, as ``fibre,x,y``."""
    import numpy as np
    rng = np.random.default_rng(seed)
    rows = []
    for f in range(n):
        c, a, ln = rng.random(2) * W, rng.random() * np.pi, rng.uniform(0.5, 1.5)
        t, nrm = np.array([np.cos(a), np.sin(a)]), np.array([-np.sin(a), np.cos(a)])
        s = np.linspace(-ln / 2, ln / 2, 2 if f % 5 else 7)          # every fifth fibre wavy
        wave = 0.03 * np.sin(2 * np.pi * s / ln) * (len(s) > 2)
        pts = np.clip(c + s[:, None] * t + wave[:, None] * nrm, 0, W)
        rows += [f"{f},{x!r},{y!r}" for x, y in pts.tolist()]
    with open(path, "w") as fh:
        fh.write("fibre,x,y\n" + "\n".join(rows) + "\n")


def femnet(*args):
    r = subprocess.run([sys.executable, "-m", "femnet", *map(str, args)], capture_output=True, text=True)
    if r.returncode:
        sys.exit(r.stderr)
    print(r.stdout.strip())


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("-o", "--outdir", default="out/user")
    p.add_argument("--fibres", type=int, default=400)
    p.add_argument("--width", type=float, default=4.0)
    p.add_argument("--seed", type=int, default=1)
    a = p.parse_args(argv)
    import numpy as np
    os.makedirs(a.outdir, exist_ok=True)
    csv = os.path.join(a.outdir, "fibres.csv")
    prob_path = os.path.join(a.outdir, "problem.json")
    write_fibres(csv, a.fibres, a.width, a.seed)
    femnet("problem", "--fibres", csv, "--crosslinks", "welded", "--kappa", 1e-4, "-o", prob_path)

    # supports: clamp the bottom edge, shear the top edge by 1 % of the width
    with open(prob_path) as fh:
        doc = json.load(fh)
    y = np.array(doc["nodes"])[:, 1]
    lo, hi = y < y.min() + 0.05 * a.width, y > y.max() - 0.05 * a.width
    doc["supports"] = ([{"node": int(i), "fix": ["x", "y", "theta"]} for i in np.nonzero(lo)[0]]
                       + [{"node": int(i), "displacement": [0.01 * a.width, 0.0]} for i in np.nonzero(hi)[0]])
    with open(prob_path, "w") as fh:
        json.dump(doc, fh)
    sol, vtu = os.path.join(a.outdir, "solution.npz"), os.path.join(a.outdir, "solution.vtu")
    femnet("solve", prob_path, "-o", sol, "--vtu", vtu)

    import pyvista as pv
    mesh = pv.read(vtu)
    u = mesh.point_data["displacement"]
    warped = mesh.copy()
    warped.points = mesh.points + 5.0 * u
    N = warped.cell_data["axial_force"]
    lim = np.quantile(np.abs(N), 0.98)
    from femnet.plot.view import quiet_offscreen
    quiet_offscreen()                   # no X-server warning (as femnet view)
    plotter = pv.Plotter(off_screen=True, window_size=(900, 900))
    plotter.add_mesh(warped, scalars=np.clip(N, -lim, lim), cmap="coolwarm", line_width=3,
                     clim=(-lim, lim), scalar_bar_args={"title": "axial force N (tension > 0)"})
    plotter.view_xy()
    png = os.path.join(a.outdir, "axial_force.png")
    plotter.screenshot(png)
    plotter.close()
    with np.load(sol, allow_pickle=False) as d:
        react = d["reaction"]
        print(f"shear force on the top edge {react[hi, 0].sum():.4g}, on the clamp "
              f"{react[lo, 0].sum():.4g} (balance {react.sum(0)})")
    print(png)


if __name__ == "__main__":
    main()
