"""Crosslink spacing of 3D random rods with a capture distance: the end
contacts (closest point at a rod end) and the rod number that realizes the
requested L/l_c (femnet.network.rods3d, "Where the crosslinks sit along a rod")."""

import numpy as np
import pytest

from femnet.errors import FemnetError
from femnet.network.density import lc_over_L, nu_from_L_over_lc
from femnet.network.rods3d import (contact_split, deposit_rods, excluded_volume, find_contacts,
                                   lc_over_L_capture, make_rod_network, nu_from_L_over_lc_capture,
                                   rod_number)


def test_split_and_d_to_zero_limit():
    for D in (1e-3, 0.05, 0.3):
        f_u, f_e = contact_split(1.0, D)
        assert f_u + 2 * f_e == pytest.approx(1.0, abs=1e-15)
        # rod i's end share: its 2 of the 4 edges of the Steiner body plus all 4 corners
        assert f_e == pytest.approx((np.pi * D * D + 4 * np.pi / 3 * D ** 3) / 2 / excluded_volume(1.0, D))
    for nu in (0.3, 2.0, 4.3, 12.0):
        assert lc_over_L_capture(nu, 1e-12) == pytest.approx(lc_over_L(nu), rel=1e-9)
    for target in (3.5, 6.0, 20.0):
        for D in (1e-3, 0.1):
            assert 1 / lc_over_L_capture(nu_from_L_over_lc_capture(target, D), D) == pytest.approx(target, rel=1e-12)
    # end contacts lengthen the spans: more crosslinks needed for the same l_c
    assert nu_from_L_over_lc_capture(6.0, 0.03) > nu_from_L_over_lc(6.0) + 0.3


def test_spacing_closed_form_against_sampled_positions():
    """The positions model itself: Poisson(nu f_u) uniform points, Poisson(nu f_e) at each end."""
    rng = np.random.default_rng(np.random.SeedSequence(77))
    nu, D, n = 4.5, 0.05, 400_000
    f_u, f_e = contact_split(1.0, D)
    k_u = rng.poisson(nu * f_u, n)
    k_lo, k_hi = rng.poisson(nu * f_e, n), rng.poisson(nu * f_e, n)
    rod = np.repeat(np.arange(n), k_u)
    x = rng.random(len(rod))
    lo = np.full(n, np.inf)
    hi = np.full(n, -np.inf)
    np.minimum.at(lo, rod, x)
    np.maximum.at(hi, rod, x)
    lo = np.minimum(lo, np.where(k_lo > 0, 0.0, np.where(k_hi > 0, 1.0, np.inf)))
    hi = np.maximum(hi, np.where(k_hi > 0, 1.0, np.where(k_lo > 0, 0.0, -np.inf)))
    k = k_u + k_lo + k_hi
    span = np.where(k >= 2, hi - lo, 0.0)
    seg = np.maximum(k - 1, 0)
    lc = span.sum() / seg.sum()
    # ratio of sums: delta-method standard error
    r = span - lc * seg
    se = r.std(ddof=1) * np.sqrt(n) / seg.sum()
    assert abs(lc - lc_over_L_capture(nu, D)) < 4 * se, (lc, lc_over_L_capture(nu, D), se)
    assert abs(lc - lc_over_L(nu)) > 10 * se             # the uniform formula misses the ends


def test_end_contacts_of_deposited_rods():
    """Share of closest points at a rod end against 2 f_e (Steiner edges + corners)."""
    rng = np.random.default_rng(5)
    D, box = 0.1, np.full(3, 2.3)
    n = rod_number(4.5, box, capture=D)[0]
    frac = []
    for _ in range(6):
        con = find_contacts(deposit_rods(n, box, 1.0, rng), D)
        frac.append(np.mean(np.abs(con.s) >= 0.5 * (1 - 1e-12)))
    frac = np.array(frac)
    mean, se = frac.mean(), frac.std(ddof=1) / np.sqrt(len(frac))
    assert abs(mean - 2 * contact_split(1.0, D)[1]) < 4 * se + 1e-3, (mean, se)


@pytest.mark.parametrize("c", [0.4, 0.2])
def test_realized_spacing_is_the_request(c):
    """Network3D.l_c (measured on the deposited rods) over seeds: the request,
    to its standard error; the uniform-position rod number fails it."""
    L_over_lc, box = 6.0, 2.2
    D = c / L_over_lc
    out = {}
    for rc in ("exact", "uniform"):
        r = np.array([L_over_lc * make_rod_network(L_over_lc, box, s, l_b=0.05, capture=D,
                                                   rod_count=rc, wrap="any").l_c
                      for s in range(1, 13)])
        out[rc] = (r.mean(), r.std(ddof=1) / np.sqrt(len(r)))
    (m, se), (m_old, se_old) = out["exact"], out["uniform"]
    assert abs(m - 1) < 4 * se, (m, se)
    assert m_old - 1 > 4 * se_old, (m_old, se_old)        # old count: l_c too long by ~2 f_e


def test_rod_count_input():
    n_old, D = rod_number(6.0, 2.2, rod_count="uniform")
    assert n_old == 1 + round(nu_from_L_over_lc(6.0) * 2.2 ** 3 / excluded_volume(1.0, D))
    assert rod_number(6.0, 2.2)[0] > n_old
    with pytest.raises(FemnetError, match="rod_count"):
        rod_number(6.0, 2.2, rod_count="poisson")
    with pytest.raises(FemnetError, match="rod_count"):
        make_rod_network(6.0, 2.2, 1, l_b=0.1, rod_count=None)
    with pytest.raises(FemnetError, match="L/l_c"):
        nu_from_L_over_lc_capture(3.0, 0.01)
