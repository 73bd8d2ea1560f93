"""The 3D memory guard (femnet.guard, femnet.solvers.memory): its estimates
against the peak RSS measured on this machine (docs/3d.md, "Memory guard"),
and the up-front refusals of ``femnet network --dim 3``, whose ways out are
flags the command has."""

import re

import pytest

from femnet.cli import build_parser, main
from femnet.guard import (box_dofs, lattice_generation_bytes, rods_generation_bytes, solver_bytes)
from femnet.solvers.memory import rods_fill

#: peak RSS (bytes) of ``femnet bulk --dim 3 --lambda-over-L 0.2 -n 1`` (one network, the
#: six strains; every one regularised, so factored twice)
#: (L/l_c, box, capture / l_c) -> peak
BULK_PEAKS = {(6, 2.2, 0.05): 0.923e9, (6, 3.0, 0.05): 2.85e9, (6, 3.5, 0.05): 4.90e9,
              (6, 4.0, 0.05): 8.50e9, (8, 2.2, 0.05): 5.67e9,
              (6, 8.7, 0.2): 14.2e9}        # the 10^6-dof benchmark (benchmarks/scale3d.py)
#: peak RSS of ``femnet network --dim 3``: rods (L/l_c, box, capture) and lattices (kind, cells)
RODS_GENERATION = {(6, 2.2, None): 133e6, (10, 2.2, None): 368e6, (10, 3.0, None): 564e6,
                   (20, 2.2, None): 973e6, (6, 2.2, 0.002): 373e6, (6, 4.0, None): 346e6}
LATTICE_GENERATION = {("sc", 40): 134e6, ("sc", 64): 271e6, ("fcc", 20): 131e6, ("fcc", 32): 257e6}


@pytest.mark.parametrize("key", sorted(BULK_PEAKS))
def test_direct_3d_estimate_within_1_5x_of_the_measured_peak(key):
    lc, box, D = key
    est = solver_bytes(box_dofs(lc, [box] * 3, 1.0, D / lc), "cholmod", 3, rods_fill(lc, D))
    assert BULK_PEAKS[key] / 1.5 <= est <= 1.5 * BULK_PEAKS[key], (key, est)


def test_generation_estimates_within_1_5x_of_the_measured_peaks():
    for (lc, box, capture), peak in RODS_GENERATION.items():
        est = rods_generation_bytes(lc, [box] * 3, 1.0, capture)
        assert peak / 1.5 <= est <= 1.5 * peak, (lc, box, capture, est, peak)
    for (kind, cells), peak in LATTICE_GENERATION.items():
        est = lattice_generation_bytes(kind, cells)
        assert peak / 1.5 <= est <= 1.5 * peak, (kind, cells, est, peak)


def network_flags():
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    return {s for a in sub.choices["network"]._actions for s in a.option_strings}


@pytest.mark.parametrize("argv", [
    ["--L-over-lc", "6", "--box", "40"],                        # a huge box
    ["--L-over-lc", "300", "--box", "3"],                        # an absurd density
    ["--L-over-lc", "1e30", "--box", "3"],
    ["--L-over-lc", "6", "--box", "2.2", "--capture", "1e-7"],   # a tiny capture distance
    ["--lattice", "fcc", "--cells", "2000"],
])
def test_network_dim3_refused_before_generating(argv, tmp_path, capsys, monkeypatch):
    import femnet.guard
    monkeypatch.setattr(femnet.guard, "available_bytes", lambda: 16e9)   # any machine alike
    out = tmp_path / "n.npz"
    assert main(["network", "--dim", "3", *argv, "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and re.search(r"needs about [0-9.e+]+ GB, more than the 16 GB available", err), err
    flags = re.findall(r"--[a-z][a-z-]*", err.split("; use ")[1])
    assert flags and set(flags) <= network_flags(), flags          # only flags the command has
    assert not out.exists()


def test_network_dim3_small_passes_the_guard(tmp_path, monkeypatch):
    import femnet.guard
    monkeypatch.setattr(femnet.guard, "available_bytes", lambda: 16e9)
    assert main(["network", "--dim", "3", "--lattice", "sc", "--cells", "3", "-o", str(tmp_path / "n.npz")]) == 0
