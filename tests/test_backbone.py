"""Rigid backbone: hung clusters found numerically and pruned (femnet.bulk.backbone)."""

from dataclasses import dataclass, replace

import numpy as np
import pytest

from femnet.bulk.backbone import rigid_backbone, singular
from femnet.bulk.tensor import bulk_dofs, elastic_tensor
from femnet.frame.assembly import element_system
from femnet.network.lattice3d import fcc
from femnet.network.model3d import Network3D, azimuth
from femnet.solvers.base import make_solver


@dataclass
class WeldedAt(Network3D):
    """A network with the crosslinks ``welded`` (n,) bool welded (the others hinged)."""

    welded: np.ndarray | None = None

    @property
    def joint(self):
        return self.welded.astype(np.int8)


def hang(frame, joints, extra, bars):
    """``frame`` plus nodes at ``extra`` (k, 3) and one single-segment rod per bar
    ``(i, j)`` (indices: frame nodes, then the new ones)."""
    pts = np.concatenate([frame.points, extra])
    seg = np.asarray(bars, np.int64)
    v = pts[seg[:, 1]] - pts[seg[:, 0]]
    t = v / np.linalg.norm(v, axis=1, keepdims=True)
    nf = int(frame.filament.max()) + 1
    return replace(frame, points=pts, segments=np.concatenate([frame.segments, seg]),
                   filament=np.concatenate([frame.filament, nf + np.arange(len(seg))]),
                   boundary=np.zeros(len(pts), bool),
                   filament_tangent=np.concatenate([frame.filament_tangent, t]),
                   filament_angle=np.concatenate([frame.filament_angle, azimuth(t)]),
                   shift=np.concatenate([frame.shift, np.zeros((len(seg), 3), np.int64)]))


@pytest.fixture(scope="module")
def frame():
    return fcc(2, a=1.0, l_b=0.3)               # hinged FCC: rigid


def same(a, b):
    return (np.array_equal(a.points, b.points) and np.array_equal(a.segments, b.segments)
            and np.array_equal(a.filament, b.filament))


def test_rigid_frame_untouched(frame):
    assert not singular(frame)
    out, rep = rigid_backbone(frame)
    assert out is frame and rep.rounds == 0


def test_triangle_on_one_ball_joint_removed(frame):
    J = 0
    p = frame.points[J]
    net = hang(frame, J, p + np.array([[0.31, 0.12, 0.07], [0.08, 0.33, 0.11]]),
               [(J, frame.n_nodes), (frame.n_nodes, frame.n_nodes + 1), (frame.n_nodes + 1, J)])
    assert singular(net)
    out, rep = rigid_backbone(net)
    assert same(out, frame)
    assert (rep.rounds, rep.removed_filaments, rep.removed_segments, rep.removed_nodes) == (1, 3, 3, 2)
    assert rep.gaps[0] > 3
    dofs, _ = bulk_dofs(out)
    make_solver(element_system(out, dofs), ("cholmod", {}))   # factors without regularisation


def test_cluster_on_a_hinge_line_removed(frame):
    J1 = 0
    k = np.nonzero((frame.segments[:, 0] == J1) & (np.abs(frame.shift).sum(axis=1) == 0))[0][0]
    J2 = int(frame.segments[k, 1])
    mid = 0.5 * (frame.points[J1] + frame.points[J2])
    n = frame.n_nodes
    net = hang(frame, None, mid + np.array([[0.05, 0.3, 0.2], [-0.1, 0.25, 0.4]]),
               [(J1, n), (J2, n), (J1, n + 1), (J2, n + 1), (n, n + 1)])
    out, rep = rigid_backbone(net)
    assert same(out, frame)
    assert (rep.removed_filaments, rep.removed_nodes) == (5, 2)


def test_welded_joint_keeps_the_cluster(frame):
    J = 0
    p = frame.points[J]
    n = frame.n_nodes
    net = hang(frame, J, p + np.array([[0.31, 0.12, 0.07], [0.08, 0.33, 0.11]]),
               [(J, n), (n, n + 1), (n + 1, J)])
    welded = np.zeros(net.n_nodes, bool)
    welded[J] = True
    w = WeldedAt(**{k: getattr(net, k) for k in net.__dataclass_fields__}, welded=welded)
    assert not singular(w)
    out, rep = rigid_backbone(w)
    assert out is w and rep.rounds == 0


def test_random_rods_moduli_unchanged_by_pruning():
    from femnet.network.rods3d import make_rod_network
    net = make_rod_network(5, [2.1] * 3, seed=2, lam=0.2)
    out, rep = rigid_backbone(net)
    assert rep.rounds >= 1 and rep.removed_filaments > 0 and not singular(out)
    C0, C1 = elastic_tensor(net).C, elastic_tensor(out).C
    # hung clusters carry no stress: equal to the regularised solve's accuracy (measured 3e-7;
    # 3e-5 on seed 1 with the rod number before 2026-12-18)
    assert np.abs(C1 - C0).max() < 1e-4 * np.abs(C0).max()
