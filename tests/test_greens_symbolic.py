"""Symbolic checks of the closed forms (femnet.continuum.greens)."""

import numpy as np
import pytest

sp = pytest.importorskip("sympy")

from femnet.continuum import greens as gr


@pytest.fixture(scope="module")
def D():
    return gr.derive_symbolic()


PTS = [(sp.Rational(3, 10), sp.Rational(2, 5)), (sp.Rational(-5, 26), sp.Rational(6, 13)),
       (sp.Rational(8, 51), sp.Rational(-5, 17)), (sp.Rational(7, 10), sp.Rational(1, 10))]


def _navier_zero(D, u):
    x, y = D["x"], D["y"]
    for comp in D["navier"](u):
        for p in PTS:
            assert sp.simplify(comp.subs({x: p[0], y: p[1]})) == 0


CIRCLE = [(sp.Rational(p * p - q * q, p * p + q * q) * sx, sp.Rational(2 * p * q, p * p + q * q) * sy)
          for p, q in [(2, 1), (3, 2), (4, 1), (5, 2), (7, 4)] for sx in (1, -1) for sy in (1, -1)]


def _clamped(D, u):
    """u = 0 at 20 exact rational points of the unit circle (more than the
    angular content of any field here can hide)."""
    x, y = D["x"], D["y"]
    for comp in u:
        for p in CIRCLE:
            assert sp.simplify(comp.subs({x: p[0], y: p[1]})) == 0


def test_monopole_navier_bc_force_origin(D):
    u = D["monopole"]
    _navier_zero(D, u)
    _clamped(D, u)
    # net force transmitted through circles of several radii: -F (F = x_hat)
    for rad in (sp.Rational(1, 4), 1):
        Fx, Fy = D["net_force"](u, rad)
        assert sp.simplify(Fx + 1) == 0 and sp.simplify(Fy) == 0
    # origin: u = O(ln r); u / ln r -> -(3 - nu)/(8 pi) along the force
    x, y, nu = D["x"], D["y"], D["nu"]
    s = sp.symbols("s", positive=True)
    lim = sp.limit(u[0].subs({x: s, y: 0}) / sp.log(s), s, 0)
    assert sp.simplify(lim + (3 - nu) / (8 * sp.pi)) == 0


def test_printed_is_family_member_with_spurious_dipole(D):
    """The printed monopole satisfies Navier, BC and carries a force, but has
    an r^-2 singularity (b3 != 0) and the wrong force normalisation."""
    x, y, nu, r = D["x"], D["y"], D["nu"], D["r"]
    c1 = (1 + nu) / (3 - nu)
    c2 = (5 + nu) / (3 - nu)
    rr = [x * x / r ** 2, x * y / r ** 2]
    fh = [1, 0]
    printed = [(4 * fh[i] * sp.log(r) - 4 * c1 * rr[i] + c2 / r ** 2 * (2 * rr[i] - fh[i])
                - r ** 2 * (2 * rr[i] - c2 * fh[i])) / (8 * sp.pi) for i in range(2)]
    _navier_zero(D, printed)
    _clamped(D, printed)
    Fx, _ = D["net_force"](printed, 1)
    # physical force carried by the printed field: 4/(3 - nu), i.e. -f scaled
    assert sp.simplify(Fx - 4 / (3 - nu)) == 0
    k = -4 / (3 - nu)
    b3 = -(5 + nu) / (16 * sp.pi)
    fam = [e.subs(D["b3"], b3) for e in D["family"]]
    for i in range(2):
        for p in PTS:
            assert sp.simplify((printed[i] - k * fam[i]).subs({x: p[0], y: p[1]})) == 0


def test_multipoles(D):
    for name in ("dipole_exact", "quadrupole_exact", "dipole_naive", "quadrupole_naive"):
        _navier_zero(D, D[name])
    _clamped(D, D["dipole_exact"])
    _clamped(D, D["quadrupole_exact"])
    # the naive (boundary-shifting) fields are NOT clamped
    x, y = D["x"], D["y"]
    assert sp.simplify(D["quadrupole_naive"][0].subs({x: 1, y: 0})) != 0
    # exact - naive is regular (polynomial): same singular part at the origin
    diff = sp.simplify(D["quadrupole_exact"][0] - D["quadrupole_naive"][0])
    assert diff.is_polynomial(x, y)


@pytest.mark.parametrize("nu_val", [0.5, -0.3])
def test_numpy_matches_symbolic(D, nu_val):
    x, y, nu = D["x"], D["y"], D["nu"]
    rng = np.random.default_rng(0)
    pts = rng.uniform(-0.7, 0.7, size=(5, 2))
    R = 1.0
    pairs = [("monopole", lambda X, Y: gr.verified_monopole(X, Y, R, nu_val)[..., :, 0]),
             ("dipole_exact", lambda X, Y: gr.verified_dipole(X, Y, R, nu_val)),
             ("dipole_naive", lambda X, Y: gr.verified_dipole(X, Y, R, nu_val, kind="naive")),
             ("quadrupole_exact", lambda X, Y: gr.verified_quadrupole(X, Y, R, nu_val)),
             ("quadrupole_naive", lambda X, Y: gr.verified_quadrupole(X, Y, R, nu_val, kind="naive"))]
    for name, fn in pairs:
        f = sp.lambdify((x, y), [e.subs(nu, nu_val) for e in D[name]], "numpy")
        ref = np.array([f(*p) for p in pts], dtype=float)
        np.testing.assert_allclose(fn(pts[:, 0], pts[:, 1]), ref, rtol=1e-12, atol=1e-13)
    # printed dipole / quadrupole fields are the printed derivatives of the printed monopole
    h = 1e-5
    X, Y = pts[:, 0], pts[:, 1]
    dmono = (gr.printed_monopole(X + h, Y, R, nu_val)[..., :, 0]
             - gr.printed_monopole(X - h, Y, R, nu_val)[..., :, 0]) / (2 * h)
    np.testing.assert_allclose(gr.printed_dipole(X, Y, R, nu_val), -dmono, rtol=1e-6)
    ddip = (gr.printed_dipole(X + h, Y, R, nu_val) - gr.printed_dipole(X - h, Y, R, nu_val)) / (2 * h)
    np.testing.assert_allclose(gr.printed_quadrupole(X, Y, R, nu_val), ddip, rtol=1e-6)
