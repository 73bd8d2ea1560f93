"""scikit-fem model of a clamped isotropic elastic disc under centred point loads.

Vector P2 elements on an isoparametric (curved-boundary) graded mesh,
:math:`u = 0` on :math:`r = R`.  Loads (physical forces, along
:math:`\\hat n = \\hat x`):

* ``monopole``: unit force at the origin vertex (nodal load; P2 vertex basis
  functions are 1 there, the edge ones 0);
* ``dipole``: :math:`+\\hat n` at :math:`+\\tfrac\\varepsilon2\\hat n`,
  :math:`-\\hat n` at :math:`-\\tfrac\\varepsilon2\\hat n`, divided by
  :math:`\\varepsilon`;
* ``quadrupole``: :math:`\\hat n` at :math:`\\pm\\varepsilon\\hat n`,
  :math:`-2\\hat n` at 0, divided by :math:`\\varepsilon^2`.

For the multipoles the stencil error is :math:`O(\\varepsilon^2)`; one
Richardson step with :math:`\\varepsilon` and :math:`\\varepsilon/2` removes it
(both solves share one factorisation).  Because the forces sit at fixed
points inside the fixed disc, the FE field is the *clamped* multipole, not
the boundary-shifting one of the Appendix.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from femnet.continuum.greens import check_params, lame_lambda
from femnet.continuum.mesh import curved_mesh, load_disc

LOADS = ("monopole", "dipole", "quadrupole")


@dataclass
class DiscSolution:
    """FE solution(s) on one mesh.

    Attributes
    ----------
    basis : skfem.Basis
        Vector P2 basis on the curved mesh.
    u : ndarray, shape (N,) or (N, 2)
        DOF vector(s); for the monopole two columns (force along x and y).
    R, mu, nu : float
    load : str
    linear_mesh : skfem.MeshTri1
        Straight-sided mesh, used to locate points.
    """

    basis: object
    u: np.ndarray
    R: float
    mu: float
    nu: float
    load: str
    linear_mesh: object

    def probes(self, x, y):
        """Interpolation matrix at points (x, y) inside the disc polygon.

        ``MeshTri2`` has no element finder; the straight mesh finds the cell
        (the curved cells contain their straight ones) and the isoparametric
        mapping is inverted by Newton's method inside skfem.
        """
        from scipy.sparse import coo_matrix

        pts = np.vstack([np.ravel(x), np.ravel(y)]).astype(float)
        b = self.basis
        cells = self.linear_mesh.element_finder()(*pts)
        loc = b.mapping.invF(pts[:, :, None], tind=cells)
        phis = np.array([b.elem.gbasis(b.mapping, loc, k, tind=cells)[0]
                         for k in range(b.Nbfun)])          # (Nbfun, 2, npts, 1)
        npts = pts.shape[1]
        rows = np.tile(np.arange(2 * npts), b.Nbfun)
        cols = b.element_dofs[:, np.tile(cells, 2)].ravel()
        return coo_matrix((phis.ravel(), (rows, cols)), shape=(2 * npts, b.N)).tocsr()

    def evaluate(self, x, y):
        """Displacement at points: shape ``x.shape + (2,)`` or, for the
        monopole, ``x.shape + (2, 2)`` (``[..., i, j]``: component i, force j)."""
        shape = np.shape(x)
        xs, ys = np.ravel(x), np.ravel(y)
        parts = []
        # chunks: scikit-fem's element finder allocates (points x candidates)
        for i in range(0, len(xs), _CHUNK):
            P = self.probes(xs[i:i + _CHUNK], ys[i:i + _CHUNK])
            v = P @ self.u                               # (2*k,) or (2*k, 2)
            k = len(xs[i:i + _CHUNK])
            parts.append(np.moveaxis(v.reshape((2, k) + v.shape[1:]), 0, 1))
        v = np.concatenate(parts)                        # (npts, 2[, 2])
        return v.reshape(shape + v.shape[1:])


#: points per call of the element finder (its memory grows as points x candidates)
_CHUNK = 256


def _point_load(sol_like, points, forces):
    """Load vector of point forces (2, k) at points (2, k): P^T f."""
    P = sol_like.probes(points[0], points[1])             # rows: [x-comps..., y-comps...]
    return P.T @ np.concatenate([forces[0], forces[1]])


def solve_disc(nu=0.5, mu=1.0, R=1.0, load="monopole", n_rings=32, grading=2.0,
               eps=0.01, richardson=True, cache_mesh=True):
    """Solve the clamped disc with scikit-fem.

    Parameters
    ----------
    nu : float
        2D Poisson ratio, in (-1, 1).
    mu : float
        Shear modulus.
    R : float
        Disc radius.
    load : {"monopole", "dipole", "quadrupole"}
        Unit-strength load at the centre, along x (the monopole also
        returns the solution for a force along y).
    n_rings, grading : int, float
        Mesh parameters (see :mod:`femnet.continuum.mesh`).
    eps : float
        Multipole stencil spacing, relative to R.
    richardson : bool
        Combine eps and eps/2 stencils as (4 u(eps/2) - u(eps)) / 3.

    Returns
    -------
    DiscSolution
    """
    import skfem
    from skfem.helpers import ddot, sym_grad, trace
    from scipy.sparse.linalg import splu

    check_params(nu, R, mu)
    if load not in LOADS:
        raise ValueError(f"load must be one of {LOADS}, got {load!r}")
    p, t = load_disc(n_rings, grading, R, cache=cache_mesh)
    mesh, m1 = curved_mesh(p, t, R)
    basis = skfem.Basis(mesh, skfem.ElementVector(skfem.ElementTriP2()), intorder=4)
    lam = lame_lambda(mu, nu)

    @skfem.BilinearForm
    def stiffness(u, v, w):
        eu, ev = sym_grad(u), sym_grad(v)
        return 2.0 * mu * ddot(eu, ev) + lam * trace(eu) * trace(ev)

    K = stiffness.assemble(basis)
    sol = DiscSolution(basis, None, R, mu, nu, load, m1)
    if load == "monopole":
        iv = int(np.argmin(np.hypot(*mesh.p)))            # origin vertex
        b = np.zeros((basis.N, 2))
        b[basis.nodal_dofs[0, iv], 0] = 1.0
        b[basis.nodal_dofs[1, iv], 1] = 1.0
    else:
        e = eps * R
        cols = []
        for s in ((e, e / 2) if richardson else (e,)):
            if load == "dipole":
                pts = np.array([[s / 2, -s / 2], [0.0, 0.0]])
                f = np.array([[1.0, -1.0], [0.0, 0.0]]) / s
            else:
                pts = np.array([[s, 0.0, -s], [0.0, 0.0, 0.0]])
                f = np.array([[1.0, -2.0, 1.0], [0.0, 0.0, 0.0]]) / s ** 2
            cols.append(_point_load(sol, pts, f))
        b = np.column_stack(cols)
    D = basis.get_dofs(mesh.boundary_facets()).all()
    I = np.setdiff1d(np.arange(basis.N), D)
    lu = splu(K[I][:, I].tocsc())
    u = np.zeros((basis.N, b.shape[1]))
    u[I] = lu.solve(b[I])
    if load != "monopole":
        u = (4 * u[:, 1] - u[:, 0]) / 3 if richardson else u[:, 0]
    sol.u = u
    return sol


def polar_samples(radii, n_theta=64):
    """Polar grid: ``theta (nr, nt)``, ``x, y (nr, nt)``; theta from n = x."""
    radii = np.asarray(radii, dtype=float)
    th = 2 * np.pi * (np.arange(n_theta) + 0.5) / n_theta - np.pi
    TH = np.broadcast_to(th, (radii.size, n_theta))
    return TH, radii[:, None] * np.cos(TH), radii[:, None] * np.sin(TH)


def fe_modes(sol, radii, n_theta=64, ms=(0, 2, 4)):
    """Mode extraction with the shared network fit (femnet.analysis.modes).

    Monopole: ``fit_monopole`` on the 2x2 response (force along n and
    perpendicular), normalised with mu_aff/mu = 1, i.e. multiplied by mu.
    Quadrupole: ``fit_dipole`` (h modes).  Returns the :class:`ModeFit`.
    """
    from femnet.analysis.modes import fit_dipole, fit_monopole

    TH, X, Y = polar_samples(radii, n_theta)
    v = sol.evaluate(X, Y) * sol.mu
    if sol.load == "monopole":
        return fit_monopole(TH, v, ms=ms)
    return fit_dipole(TH, v, ms=ms)


def annulus_error(sol, exact, r0=0.1, norm="L2"):
    """Relative L2 error of a solution over the annulus r0 R < r < R.

    Parameters
    ----------
    sol : DiscSolution
    exact : callable
        ``exact(x, y)`` -> array ``x.shape + (2,)`` for the x-load field.
    r0 : float
        Inner radius relative to R.

    Returns
    -------
    float
        :math:`\\|u_h - u\\|_{L^2(A)} / \\|u\\|_{L^2(A)}`, by quadrature on the
        mesh (elements whose centroid lies in the annulus, order-6 rule).
    """
    import skfem

    basis = sol.basis
    mesh = basis.mesh
    cen = mesh.p[:, mesh.t].mean(axis=1)
    sel = np.nonzero(np.hypot(*cen) > r0 * sol.R)[0]
    qb = skfem.Basis(mesh, basis.elem, elements=sel, intorder=6)
    u = sol.u[:, 0] if sol.u.ndim == 2 else sol.u
    uh = np.asarray(qb.interpolate(u))                   # (2, nel, nq)
    xq = qb.mapping.F(qb.X, tind=sel)                    # (2, nel, nq)
    ue = np.moveaxis(exact(xq[0], xq[1]), -1, 0)
    dx = qb.dx
    err = np.sqrt(np.sum(np.sum((uh - ue) ** 2, axis=0) * dx))
    ref = np.sqrt(np.sum(np.sum(ue ** 2, axis=0) * dx))
    return err / ref
