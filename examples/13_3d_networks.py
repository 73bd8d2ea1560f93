"""3D fibre networks (issue 21): lattice closed forms, random-rod moduli against the
affine limit, and the 3D periodic continuum Green's function (docs/3d.md).

    python examples/13_3d_networks.py -o figures/       # the figures of docs/3d.md
    python examples/13_3d_networks.py -o /tmp/f --small # tiny (the tests run this)

1. The welded simple-cubic lattice: femnet's 6 x 6 tensor (six strains, one
   factorization, :func:`femnet.bulk.elastic_tensor`) against the closed form
   :func:`femnet.network.lattice3d.simple_cubic_moduli` (printed).
2. Random rods (:func:`femnet.network.make_rod_network`): G / G_aff and the
   stretching fraction under shear against lambda / L, the same geometries at
   every stiffness (figure ``fig3d_rods_lambda.png``).
3. The periodic Green's function of an isotropic continuum in a cube
   (:func:`femnet.continuum.greens3d.periodic_greens3d`) against the Kelvin
   solution along the box axis (figure ``fig3d_continuum_greens.png``).
Prints markdown tables; every random draw from the seed ``--seed``.
"""

import argparse
import os

import numpy as np


def lattice_table(n, l_b):
    from femnet.bulk import elastic_tensor
    from femnet.network import simple_cubic
    from femnet.network.lattice3d import Welded, simple_cubic_moduli

    net = simple_cubic(n, l_b=l_b)
    C = elastic_tensor(Welded(net)).C
    ref = simple_cubic_moduli(1.0, net.mu, net.kappa, "welded")
    print(f"\n## Welded simple-cubic lattice, {n}^3 sites, l_b = {l_b:g}\n")
    print("| component | femnet | closed form |\n|---|---|---|")
    for (i, j), name in (((0, 0), "C11"), ((0, 1), "C12"), ((3, 3), "C44")):
        print(f"| {name} | {C[i, j]:.12g} | {ref[i, j]:.12g} |")
    err = np.abs(C - ref).max() / np.abs(ref).max()
    print(f"\nlargest difference: {err:.1e} of the largest entry")
    return err


def rods_scan(L_over_lc, box, lams, n, seed):
    from femnet.bulk import elastic_tensor, moduli
    from femnet.network import make_rod_network
    rows = {lam: [] for lam in lams}
    for i in range(n):
        base = make_rod_network(L_over_lc, [box] * 3, seed + i, lam=lams[0])
        for lam in lams:
            l_b = base.l_c * (base.l_c / lam) ** 3          # lambda = l_c (l_c / l_b)^(1/3)
            sol = elastic_tensor(base.with_stiffness(l_b))
            if sol.status == "floppy":
                continue
            G, G_aff = moduli(sol.C)["G"], moduli(sol.C_aff)["G"]
            rows[lam].append((G / G_aff, sol.sfrac_shear))
    print(f"\n## Random rods, L/l_c = {L_over_lc:g}, box {box:g}^3, {n} networks\n")
    print("| lambda/L | G/G_aff | stretching fraction (shear) | networks |\n|---|---|---|---|")
    out = []
    for lam in lams:
        a = np.array(rows[lam]).reshape(-1, 2)
        m = a.mean(axis=0) if len(a) else np.full(2, np.nan)
        e = a.std(axis=0, ddof=1) / np.sqrt(len(a)) if len(a) > 1 else np.full(2, np.nan)
        out.append((lam, *m, *e))
        print(f"| {lam:g} | {m[0]:.3g} ± {e[0]:.2g} | {m[1]:.3g} ± {e[1]:.2g} | {len(a)} |")
    return np.array(out)


def continuum_line(nu, npts):
    from femnet.continuum.greens3d import kelvin3d, periodic_greens3d
    box = np.ones(3)
    r = np.linspace(0.03, 0.45, npts)
    x = np.column_stack([r, np.zeros_like(r), np.zeros_like(r)])
    G = periodic_greens3d(x, box, nu)
    K = kelvin3d(x, nu)
    return r, G[:, 0, 0], K[:, 0, 0], G[:, 1, 1], K[:, 1, 1]


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("-o", "--out", default="figures")
    p.add_argument("--small", action="store_true", help="tiny sizes (seconds)")
    p.add_argument("--seed", type=int, default=1)
    a = p.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    err = lattice_table(3 if a.small else 6, 0.1)
    lams = [0.05, 1.0] if a.small else [0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0]
    scan = rods_scan(6.0 if a.small else 8.0, 2.2 if a.small else 2.6, lams,
                     1 if a.small else 4, a.seed)
    fig, ax = plt.subplots(figsize=(5, 3.6))
    ax.errorbar(scan[:, 0], scan[:, 1], yerr=scan[:, 3], marker="o", label="G / G_aff")
    ax.errorbar(scan[:, 0], scan[:, 2], yerr=scan[:, 4], marker="s", label="stretching fraction")
    ax.set_xscale("log")
    ax.set_xlabel("lambda / L")
    ax.set_ylim(0, 1.05)
    ax.legend()
    ax.set_title("3D random rods: bending to stretching")
    fig.tight_layout()
    fig.savefig(os.path.join(a.out, "fig3d_rods_lambda.png"), dpi=120)
    r, gxx, kxx, gyy, kyy = continuum_line(0.25, 12 if a.small else 60)
    fig, ax = plt.subplots(figsize=(5, 3.6))
    ax.plot(r, gxx, "-", label="periodic G_xx (along r)")
    ax.plot(r, kxx, "--", label="Kelvin G_xx")
    ax.plot(r, gyy, "-", label="periodic G_yy (across r)")
    ax.plot(r, kyy, "--", label="Kelvin G_yy")
    ax.set_xlabel("r / W")
    ax.set_ylabel("G mu W")
    ax.legend()
    ax.set_title("3D periodic continuum, nu = 1/4")
    fig.tight_layout()
    fig.savefig(os.path.join(a.out, "fig3d_continuum_greens.png"), dpi=120)
    return err


if __name__ == "__main__":
    main()
