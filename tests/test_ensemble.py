"""Ensemble runner: seeds, determinism across workers / interruptions, storage, linearity."""

import json

import h5py
import numpy as np
import pytest

from femnet.ensemble import Store, make_network, make_params, response_tensor, run_ensemble
from femnet.ensemble.runner import network_result
from femnet.runs.runner import run_block, single_threaded_blas
from femnet.errors import FemnetError
from femnet.frame.response import solve

SMALL = dict(nr=8, nt=16, nc=8, n_batches=8)


def params(seed=3, R=0.5, **kw):
    return make_params(29.1, R, seed, lam=0.191, **{**SMALL, **kw})


def arrays(path):
    s = Store.load(path)
    return dict(polar=s.polar, energy=s.energy, scalars=s.scalars, cart=s.cart,
                n_done=s.n_done, fails=s.fail_index)


def assert_same(a, b):
    for k in a:
        assert np.array_equal(a[k], b[k]), k


@pytest.fixture(scope="module")
def straight(tmp_path_factory):
    path = tmp_path_factory.mktemp("ens") / "straight.h5"
    run_ensemble(str(path), 12, params(), workers=1, progress=False)
    return arrays(path)


def test_network_seeds_depend_on_index_only():
    p = params()
    a, b = make_network(p, 5), make_network(p, 5)
    assert np.array_equal(a.points, b.points)
    assert not np.array_equal(make_network(p, 6).points[:3], a.points[:3])


def test_workers_give_identical_accumulators(tmp_path, straight):
    path = tmp_path / "w2.h5"
    run_ensemble(str(path), 12, params(), workers=2, block=1, progress=False)
    assert_same(arrays(path), straight)


def test_resume_and_extend_identical(tmp_path, straight):
    path = str(tmp_path / "ext.h5")
    run_ensemble(path, 5, params(), workers=1, progress=False)
    assert Store.load(path).n_done == 5
    run_ensemble(path, 9, params(), workers=2, block=3, progress=False)   # extend, other layout
    run_ensemble(path, 12, params(), workers=1, progress=False)
    assert_same(arrays(path), straight)
    # asking for fewer than done changes nothing
    run_ensemble(path, 4, params(), workers=1, progress=False)
    assert_same(arrays(path), straight)


def test_dask_local_cluster_identical(tmp_path, straight):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        path = tmp_path / "dask.h5"
        run_ensemble(str(path), 12, params(), scheduler=cluster.scheduler_address,
                     block=2, progress=False)
    assert_same(arrays(path), straight)


def test_file_contents(tmp_path):
    path = tmp_path / "f.h5"
    run_ensemble(str(path), 3, params(), workers=1, progress=False)
    with h5py.File(path) as f:
        a = f.attrs
        assert a["format"] == "femnet-ensemble"
        assert a["n_done"] == 3 and a["seed"] == 3 and a["n_batches"] == 8
        assert a["femnet_version"]
        assert a["mu_aff"] > 0 and a["lam"] == pytest.approx(0.191)
        assert sum(json.loads(a["failures"]).values()) + a["n_ok"] == 3
        assert f["polar"].shape == (8, 8, 16, 13)
        assert f["energy"].shape == (8, 8, 6)
        # networks 0..2 sit in batches 0..2
        assert np.all(f["scalars"][:3, 0] + 0 <= 1) and f["scalars"][3:, 0].sum() == 0
    assert not (tmp_path / "f.h5.tmp").exists()


def test_parameter_mismatch_is_an_error(tmp_path):
    path = str(tmp_path / "m.h5")
    run_ensemble(path, 1, params(), workers=1, progress=False)
    with pytest.raises(FemnetError, match="was made with"):
        run_ensemble(path, 2, params(seed=4), workers=1, progress=False)
    with pytest.raises(FemnetError, match="was made with"):
        run_ensemble(path, 2, make_params(20.0, 0.5, 3, lam=0.191, **SMALL), workers=1,
                     progress=False)


def test_failures_are_counted_and_done():
    # very sparse: most networks have no crosslink near the centre or no spanning cluster
    p = make_params(3.0, 0.5, 1, lam=0.5, **SMALL)
    res = run_block(p, 0, 8, network_result)
    reasons = [r for r in res if isinstance(r, str)]
    assert reasons and set(reasons) <= {"generation", "floppy", "ill_conditioned", "solve"}


def test_bad_parameters():
    with pytest.raises(FemnetError):
        make_params(-1, 1.0, 1, lam=0.191)
    with pytest.raises(FemnetError):
        make_params(29.1, 1.0, 1)
    with pytest.raises(FemnetError):
        make_params(29.1, 0.0, 1, lam=0.191)
    with pytest.raises(FemnetError):
        make_params(29.1, 1.0, -1, lam=0.191)
    with pytest.raises(FemnetError):
        make_params(29.1, 1.0, 1, lam=0.191, nt=2)


@pytest.mark.parametrize("alpha", [37.0, 123.0, -70.0])
def test_force_at_any_angle_is_the_linear_combination(alpha):
    net = make_network(params(R=0.7), 2)
    sols = solve(net, [("monopole", {"angle": 0}), ("monopole", {"angle": 90}),
                             ("dipole", {}), ("monopole", {"angle": alpha})])
    G, _ = response_tensor(net, sols)
    a = np.deg2rad(alpha)
    combo = np.cos(a) * G[:, :, 0] + np.sin(a) * G[:, :, 1]
    direct = sols[3].displacement
    assert np.max(np.abs(combo - direct)) <= 1e-9 * np.max(np.abs(direct))


def test_single_threaded_blas_restores():
    from femnet.runs.runner import _blas_thread_controls
    ctl = _blas_thread_controls()
    before = [g() for g, _ in ctl]
    with single_threaded_blas():
        assert all(g() == 1 for g, _ in ctl)
    assert [g() for g, _ in ctl] == before


def test_network_result_matches_run_block():
    p = params()
    a = network_result(p, 4)
    b = run_block(p, 4, 5, network_result)[0]
    for k in a:
        assert np.array_equal(a[k], b[k])
