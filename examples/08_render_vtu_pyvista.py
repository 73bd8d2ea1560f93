"""Write one solved network as VTU and render it off-screen with pyvista.

The VTU (line cells, ``displacement`` point data, ``stretch_energy`` /
``bend_energy`` / ``filament`` cell data) is what ``femnet solve --vtu``
writes; here it is read back with pyvista and drawn coloured by the bending
energy, with the nodes displaced by the (scaled) point-force response.

    python examples/08_render_vtu_pyvista.py -o out/render
"""

import argparse
import os


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("-o", "--outdir", default="out/render")
    p.add_argument("--seed", type=int, default=1)
    a = p.parse_args(argv)

    import numpy as np
    import pyvista as pv

    from femnet.frame.response import solve
    from femnet.io.vtu import write_vtu
    from femnet.network import make_disc_network

    os.makedirs(a.outdir, exist_ok=True)
    net = make_disc_network(29.1, 1.0, seed=a.seed, lam=0.191)
    (sol,) = solve(net, [("monopole", {"angle": 90})])
    vtu = os.path.join(a.outdir, "network.vtu")
    write_vtu(vtu, net, sol)

    mesh = pv.read(vtu)
    u = mesh.point_data["displacement"]
    warped = mesh.copy()
    warped.points = mesh.points + 0.05 * u / np.abs(u).max()
    e = warped.cell_data["bend_energy"]
    warped.cell_data["log10 bend energy"] = np.log10(np.maximum(e, e.max() * 1e-6))
    from femnet.plot.view import quiet_offscreen
    quiet_offscreen()                   # no X-server warning (as femnet view)
    plotter = pv.Plotter(off_screen=True, window_size=(800, 800))
    plotter.add_mesh(warped, scalars="log10 bend energy", line_width=2, cmap="viridis")
    plotter.view_xy()
    png = os.path.join(a.outdir, "network.png")
    plotter.screenshot(png)
    plotter.close()
    print(f"{vtu}\n{png}")


if __name__ == "__main__":
    main()
