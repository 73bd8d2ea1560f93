"""Networks and solutions as plain ``.npz`` files (``numpy.load`` reads them).

Network keys: ``points`` (n, 2) float, ``segments`` (m, 2) int, ``filament``
(m,) int, ``boundary`` (n,) bool, ``filament_angle`` (nf,) float, ``origin``
int, ``origin_filaments`` (2,) int, scalars ``L l_c l_b kappa mu R seed lam
L_over_lc n_contracted min_segment n_redrawn``, plus ``format`` = "femnet-network",
``femnet_version``; periodic networks add ``box`` (2,) and ``shift`` (m, 2).

Solution keys: ``displacement`` (n, 2), ``force`` (n, 2) (zero for a dipole),
``stretch_energy``/``bend_energy`` (m,), ``midpoint_displacement`` (m, 2),
``load`` (JSON text describing the load), ``residual``, ``format`` =
"femnet-solution", ``femnet_version``, plus the network keys.

Everything is loaded with ``allow_pickle=False``: a file is data, never code.
"""

import json
import zipfile

import numpy as np

from femnet import __version__
from femnet.errors import FemnetError
from femnet.network.model import Network

SCALARS = ("L", "l_c", "l_b", "kappa", "mu", "R", "seed", "lam", "L_over_lc",
           "n_contracted", "min_segment", "origin", "n_redrawn")
ARRAYS = ("points", "segments", "filament", "boundary", "filament_angle", "origin_filaments")


def network_arrays(net):
    d = {k: getattr(net, k) for k in ARRAYS}
    d.update({k: np.asarray(getattr(net, k)) for k in SCALARS})
    if net.box is not None:
        d["box"] = net.box
        d["shift"] = net.shift
    return d


def save_network(path, net):
    np.savez_compressed(path, format="femnet-network", femnet_version=__version__,
                        **network_arrays(net))


def _open(path, kind):
    try:
        data = np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise FemnetError(f"{path}: no such file") from None
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise FemnetError(f"{path}: not a readable .npz file ({type(exc).__name__})") from None
    if not hasattr(data, "files") or "format" not in data.files or str(data["format"]) != kind:
        raise FemnetError(f"{path}: not a {kind} file")
    return data


def network_from_arrays(data, path="file"):
    try:
        vals = {k: data[k] for k in ARRAYS}
        for k in SCALARS:
            vals[k] = data[k].item()
        for k in ("seed", "n_contracted", "origin", "n_redrawn"):
            vals[k] = int(vals[k])
        if "box" in data.files:
            vals["box"], vals["shift"] = data["box"], data["shift"]
    except KeyError as exc:
        raise FemnetError(f"{path}: missing key {exc.args[0]!r}") from None
    net = Network(**vals)
    n = len(net.points)
    if (net.points.ndim != 2 or net.points.shape[1] != 2 or net.segments.ndim != 2
            or (len(net.segments) and (net.segments.min() < 0 or net.segments.max() >= n))
            or len(net.boundary) != n or len(net.filament) != len(net.segments)):
        raise FemnetError(f"{path}: inconsistent network arrays")
    return net


def load_network(path):
    """Read a network written by :func:`save_network`."""
    return network_from_arrays(_open(path, "femnet-network"), path)


def save_solution(path, net, sol, midpoint_displacement=None, forces=None):
    """Write a network solution; ``forces`` (from
    :func:`femnet.frame.forces.frame_results`) adds rotation, member forces and
    reactions (the keys of :data:`SOLUTION_KEYS`)."""
    extra = {}
    if forces is not None:
        extra.update({k: forces[k] for k in ("rotation", "axial_force", "shear_force", "moment",
                                             "reaction")})
        extra["status"] = "ok"
    if midpoint_displacement is not None:
        extra["midpoint_displacement"] = midpoint_displacement
    if sol.stretch_energy is not None:
        extra["stretch_energy"], extra["bend_energy"] = sol.stretch_energy, sol.bend_energy
    np.savez_compressed(
        path, format="femnet-solution", femnet_version=__version__,
        displacement=sol.displacement, force=sol.load.force,
        load=json.dumps(sol.load.description), residual=np.max(sol.info.residual),
        solver=sol.info.method, **extra, **network_arrays(net))


def load_solution(path):
    """``(network, dict of solution arrays)``; ``load`` is decoded from JSON."""
    data = _open(path, "femnet-solution")
    out = {k: data[k] for k in data.files if k not in ARRAYS and k not in SCALARS}
    out["load"] = json.loads(str(data["load"]))
    return network_from_arrays(data, path), out


#: keys of a solution file that every solve writes (problem files and networks)
SOLUTION_KEYS = ("displacement", "rotation", "axial_force", "shear_force", "moment",
                 "stretch_energy", "bend_energy", "reaction")


def save_problem_solution(path, sol, extra=None):
    """Write a :class:`~femnet.problem.linear.ProblemSolution` (format
    ``femnet-problem-solution``).

    Keys: :data:`SOLUTION_KEYS` plus ``spring_energy`` (s,), ``reaction_moment``
    (n,), ``applied_force`` (n, 2), ``residual``, ``status``, ``solver``,
    ``notes`` (JSON list), the geometry (``points``, ``segments``,
    ``filament``, ``fix``, ``box``/``shift`` when periodic) and ``problem``:
    the whole problem file as JSON text, so the solution is reproducible from
    the file alone.  ``extra``: more arrays (the nonlinear load path ``path_*``).
    """
    import json
    from femnet.io.atomic import atomic_write
    from femnet.problem.jsonio import problem_to_dict
    p = sol.problem
    geo = dict(points=p.points, segments=p.segments, filament=p.filament, fix=p.fix)
    if p.box is not None:
        geo.update(box=p.box, shift=p.shift)
    arrays = {k: getattr(sol, k) for k in SOLUTION_KEYS}
    with atomic_write(path, "wb") as fh:
        np.savez_compressed(
            fh, format="femnet-problem-solution", femnet_version=__version__,
            spring_energy=sol.spring_energy, reaction_moment=sol.reaction_moment,
            applied_force=sol.applied_force, residual=sol.residual, status="ok",
            solver=sol.info.method, notes=json.dumps(sol.notes),
            problem=json.dumps(problem_to_dict(p)), **arrays, **geo, **(extra or {}))
