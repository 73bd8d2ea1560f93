import numpy as np
import pytest

from femnet.network.model import Network


def frame_network(points, filaments, pinned, kappa=1.0, mu=1.0, origin=-1):
    """Hand-built network: ``filaments`` is a list of node-index chains (straight)."""
    points = np.asarray(points, float)
    segs, fil, angles = [], [], []
    for f, chain in enumerate(filaments):
        d = points[chain[-1]] - points[chain[0]]
        angles.append(np.arctan2(d[1], d[0]))
        for a, b in zip(chain[:-1], chain[1:]):
            segs.append((a, b))
            fil.append(f)
    boundary = np.zeros(len(points), bool)
    boundary[list(pinned)] = True
    l_b = np.sqrt(kappa / mu)
    return Network(points=points, segments=np.array(segs), filament=np.array(fil),
                   boundary=boundary, filament_angle=np.array(angles), l_b=l_b,
                   kappa=kappa, mu=mu, l_c=1.0, origin=origin,
                   origin_filaments=np.array([0, 1 if len(filaments) > 1 else 0]))


@pytest.fixture(scope="session")
def ref_net():
    from femnet.network import make_disc_network
    return make_disc_network(29.1, R=1.0, seed=11, lam=0.191)


def kill_when(cmd, done, timeout=60):
    """Start ``cmd`` and kill -9 it as soon as ``done()`` is true (or after ``timeout`` s)."""
    import os
    import signal
    import subprocess
    import time
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.time()
    try:
        while time.time() - t0 < timeout and not done():
            time.sleep(0.02)
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
