"""``femnet shear --dim 3``: large simple shear of periodic 3D lattices (femnet.nonlinear.shear)
against the linear elastic tensor, the virial, finite differences and the cubic symmetry;
the command line, its resumable HDF5 file and its refusals."""

import json

import h5py
import numpy as np
import pytest

from femnet.bulk.ensemble import make_lattice
from femnet.bulk.tensor import elastic_tensor
from femnet.cli import main
from femnet.nonlinear.shear import COLUMNS_3D, shear_run, simple_shear, strain_steps

WELDED = dict(kind="sc", cells=3, crosslinks="welded")
#: Voigt index of the shear of each plane
VOIGT = {"xy": 5, "yx": 5, "zx": 4, "xz": 4, "yz": 3, "zy": 3}


def test_simple_shear_names_the_moving_and_the_gradient_axis():
    assert np.array_equal(simple_shear(3, "zx"), [[0, 0, 0], [0, 0, 0], [1, 0, 0]])
    assert np.array_equal(simple_shear(2), [[0, 1], [0, 0]])
    for bad in ("xx", "xz", "x", 3):
        with pytest.raises(Exception, match="shear must be two different axes"):
            simple_shear(2, bad)


@pytest.mark.parametrize("shear", ["xy", "zx", "yz"])
def test_diluted_lattice_starts_at_its_linear_tensor_and_its_virial_balances(shear):
    """Every shear plane of a diluted welded cubic lattice: the tangent modulus at gamma = 0
    is the linear tensor's C_44 / C_55 / C_66 (1e-12), the stress equals the image-force
    sum over the box faces at every strain (the virial, 1e-8), rises as G gamma at the
    first strain and has the tangent modulus as its derivative (central differences,
    O(h^2))."""
    lat = dict(WELDED, p=0.8)
    C = elastic_tensor(make_lattice(seed=2, l_b=0.1, **lat)).C
    g = strain_steps(0.3, 6, "linear")
    r = shear_run(0.0, None, 2, g, lattice=lat, l_b=0.1, shear=shear)
    S, K = r.values["stress"], r.values["modulus"]
    assert r.status == "ok"
    assert abs(K[0] / C[VOIGT[shear], VOIGT[shear]] - 1) < 1e-12
    assert np.abs(r.values["stress_image"] - S).max() < 1e-8 * S[-1]
    assert abs(S[1] / (K[0] * g[1]) - 1) < 0.05
    fd = (S[2:] - S[:-2]) / (g[2:] - g[:-2])
    assert np.abs(fd / K[1:-1] - 1).max() < 0.02
    assert K[-1] > 1.5 * K[0]                             # it stiffens
    normal = r.values[f"sigma_{shear[1]}{shear[1]}"]
    np.testing.assert_array_equal(r.values["normal_stress"], normal)
    assert np.all(normal[1:] > 0)                          # the plates are pulled together


def test_cubic_lattice_shears_alike_in_every_plane():
    """The undiluted welded simple-cubic lattice is symmetric under permutations of the
    axes: the curves of xy, yz, zx and yx agree to the Newton tolerance and the normal
    stresses permute with the axes."""
    g = strain_steps(0.5, 4)
    out = {s: shear_run(0.0, None, 1, g, lattice=dict(WELDED, p=1.0), l_b=0.1, shear=s)
           for s in ("xy", "yz", "zx", "yx")}
    ref = out["xy"].values
    for s, r in out.items():
        for k in ("stress", "modulus", "energy", "normal_stress", "sfrac"):
            assert np.abs(r.values[k] - ref[k]).max() <= 1e-6 * np.abs(ref[k]).max(), (s, k)
        # gradient axis, moving axis, the third: the same normal stress in each
        third = ({"x", "y", "z"} - set(s)).pop()
        for mine, theirs in ((s[1], "y"), (s[0], "x"), (third, "z")):
            np.testing.assert_allclose(r.values[f"sigma_{mine}{mine}"], ref[f"sigma_{theirs}{theirs}"],
                                       rtol=1e-6, atol=1e-6 * ref["sigma_yy"].max())
    assert ref["modulus"][-1] > 4 * ref["modulus"][0] and np.all(ref["buckled"] == 0)


def run_cli(args, capsys):
    code = main(args)
    out = capsys.readouterr()
    return code, out.out, out.err


def test_cli_dim3_lattice_table_npz_and_resumable_h5(tmp_path, capsys):
    base = ["shear", "--dim", "3", "--lattice", "sc", "--cells", "3", "--crosslinks", "welded", "--l-b",
            "0.1", "--bond-p", "0.8", "--steps", "3", "--shear", "zx", "--csv"]
    code, out, _ = run_cli(base + ["-n", "2", "-o", str(tmp_path / "r.npz")], capsys)
    assert code == 0
    lines = out.strip().splitlines()
    assert lines[0] == ",".join(COLUMNS_3D) and len(lines) == 5
    d = np.load(tmp_path / "r.npz", allow_pickle=False)
    assert tuple(d["columns"]) == COLUMNS_3D and d["network_sigma_zz"].shape == (2, 4)
    p = json.loads(str(d["parameters"]))
    assert p["lattice"] == {"kind": "sc", "cells": 3, "p": 0.8, "crosslinks": "welded"} and p["shear"] == "zx"
    h5 = str(tmp_path / "r.h5")
    assert run_cli(base + ["-n", "1", "-o", h5, "-q"], capsys)[0] == 0
    assert run_cli(base + ["-n", "2", "-o", h5, "-q"], capsys)[0] == 0      # extended
    with h5py.File(h5) as f:
        assert int(f.attrs["n_done"]) == 2 and json.loads(f.attrs["fields"])[-1] == "buckled"
        np.testing.assert_array_equal(f["network_stress"][...], d["network_stress"])
        np.testing.assert_array_equal(f["table"][...], d["table"])
    code, again, _ = run_cli(base + ["-n", "2", "-o", h5, "-q"], capsys)    # complete: the table
    assert code == 0 and again == out


@pytest.mark.parametrize("args, message", [
    (["--capture", "0.01"], "--capture needs --dim 3"),
    (["--dim", "3", "--shear", "xx"], "argument --shear: shear must be two different axes"),
    (["--shear", "xz"], "argument --shear"),
    (["--dim", "3", "--lattice", "sc", "--box", "3"], "--box applies to random networks"),
    (["--dim", "3", "--cells", "3"], "--cells needs --lattice"),
    (["--dim", "3", "--box", "3", "3"], "argument --box: expected one side or three"),
])
def test_cli_dim3_refusals(args, message, tmp_path, capsys):
    code, _, err = run_cli(["shear", "-n", "1", "--steps", "2", *args], capsys)
    assert code == 2 and message in err and "femnet: error:" in err
