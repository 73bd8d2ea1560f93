r"""Corotational beam elements in 3D: finite rotations, twist, the consistent tangent.

:class:`Frame3D` is the 3D counterpart of :class:`~femnet.nonlinear.corotational.Frame`
with the same interface (``state``, ``residual``, ``energy``, ``tangent`` as an
:class:`~femnet.frame.assembly.ElementSystem` with ``w = 12``, ...), so the path
machinery of :mod:`femnet.nonlinear` serves both dimensions.

**Dofs.**  Each element end has three translations and the *total rotation vector*
``psi`` (axis times angle) of its node's triad, ``R = exp(psi)``; Newton updates
them additively (as in 2D), and the tangent carries the map from ``psi`` to spins
``delta R R^T = [T(psi) delta psi]_x``, ``T(psi) = I + (1 - cos th)/th^2 [psi]_x + (th -
sin th)/th^3 [psi]_x^2`` (Ibrahimbegovic, Frey & Kozar 1995; Ibrahimbegovic 1997;
Crisfield 1997, vol. 2, ch. 17): the tangent in ``psi`` is ``T^T K_w T + sym
d(T^T m)/d psi`` at fixed spin moment ``m``.  ``T`` is singular at ``|psi| = 2 pi``;
:meth:`Frame3D.rewrap` replaces a rotation vector beyond ``1.25 pi`` by the
equivalent one of norm ``2 pi - |psi|`` between load steps.

**Kinematics of one element** ``a -> b`` (reference vector ``v0``, tangent ``t0``,
reference normal ``n1`` perpendicular to it): the current chord ``v = v0 + u_b -
u_a`` (length ``l``, direction ``r1``), the end tangents ``t_i = R_i t0`` and normals
``p_i = R_i n1``.  The local deformation, independent of any choice of axes
perpendicular to the chord:

* the *bending rotation* of each end, ``b_i = th_i (r1 x t_i) / |r1 x t_i|``, ``th_i =
  angle(r1, t_i)``: the rotation vector of the smallest rotation taking the chord
  to the end tangent (perpendicular to ``r1``; in a plane it is the 2D element's
  ``t_a = theta_a - alpha`` times the plane's normal, exactly);
* the *twist* ``phi = phi_t + r1 . (b_a x b_b) / 2``: ``phi_t`` the angle about ``r1``
  between the end normals carried to the chord by those smallest rotations, ``p~_i =
  p_i - (r1.p_i)/(1 + r1.t_i) (r1 + t_i)`` (parallel transport, as in discrete elastic
  rods: Bergou et al. 2008; its spin gradient is ``a_b = (t_b + r1)/(1 + c_b)`` at
  ``b``, ``-a_a`` at ``a`` and ``(k_a - k_b)/l``, ``k_i = (t_i x r1)/(1 + c_i)``, on the
  chord: the holonomy of the transports).  On a helix of curvature ``k`` and torsion
  ``tau`` the transported angle alone is ``h tau (1 + h^2 k^2 / 24)`` and the
  correction ``-h^3 k^2 tau / 24``: with it the twist is exact to ``O(h^4)`` relative
  (measured: 4.5e-6, 2.9e-7, 1.9e-8 at h k = 0.4, 0.2, 0.1), without it a cantilever
  under a tip torque and force converged as ``h^2`` (1.8e-3, 4.4e-4, 1.1e-4 in the tip
  rotation at 2, 4, 8 elements) instead of ``h^4`` (1.4e-6, 8.9e-8, 5.6e-9); it vanishes
  in a plane;
* the chord extension ``e = l - l0``.

**Local element**: the beam-column of 2D in both bending planes plus St-Venant
torsion,

.. math::

    W = \frac{\mu}{2 l_0} e_f^2 + \frac{\kappa}{2 l_0} (4 |b_a|^2 + 4 b_a\cdot b_b
        + 4 |b_b|^2) + \frac{\kappa_t}{2 l_0} \phi^2, \qquad
    e_f = e + \frac{l_0}{30} (2 |b_a|^2 - b_a\cdot b_b + 2 |b_b|^2),

the fibre extension including the arc length of the bowed cubic (so one element
buckles in itself, at ``12 kappa / l^2`` pinned, in any plane).  At zero
displacement the tangent is the linear element of :mod:`femnet.frame.elements`;
rigid motions of any size cost nothing; a planar problem gives the 2D element's
energy exactly.

**Tangent** (exact second derivatives): with ``y = (l, b_a, b_b, phi)`` and ``J =
dy/d(u, w)`` (``w`` the end spins), ``K_w = J^T D J + sum_j (dW/dy_j) d^2 y_j``; ``D``
is the 2D element's: ``mu/l0`` on ``w_f = de_f/dy``, ``6 kappa/l0 + 3 N l0/30`` on
``(b_a + b_b)/sqrt 2``, ``2 kappa/l0 + 5 N l0/30`` on ``(b_a - b_b)/sqrt 2`` (per
component), ``kappa_t/l0`` on ``phi``.  In the rank-one form of
:class:`~femnet.frame.assembly.ElementSystem` the material part is 8 terms (stretch,
3 + 3 bending, twist) and the rest (the ``d^2 y`` terms and the ``psi`` map) the 9
eigenpairs of one 9 x 9 matrix per element in ``(u_b - u_a, psi_a, psi_b)``.

**Rotational springs** (welded-to-spring crosslinks, :mod:`femnet.frame.dofs`):
``k/2 |log(R_i R_j^T)|^2`` between two rotation vectors (exact for finite
relative rotations; in the linear limit the linear solve's ``k/2 |theta_i -
theta_j|^2``).  **Loads** on rotation dofs are conjugate to the rotation vector
(potential ``-lam M . psi``: a dead moment for rotations about a fixed axis).
"""

from dataclasses import dataclass, field

import numpy as np

from femnet.errors import FemnetError
from femnet.frame.assembly import ElementSystem
from femnet.frame.elements import KAPPA_T_RATIO, local_frames
from femnet.nonlinear.corotational import Frame, normalise_frame

#: rank-one terms per element of the 3D tangent: 8 material (stretch, 3 + 3 bending,
#: twist), 9 geometric (one 9 x 9 matrix per element, eigenpairs)
MATERIAL_TERMS, GEOMETRIC_TERMS = 8, 9
#: bending rows of the material terms (the mode's bending energy, :mod:`~femnet.nonlinear.refine`)
BEND_ROWS = slice(1, 7)
#: rotation vectors are rewrapped (:meth:`Frame3D.rewrap`) beyond this norm
REWRAP = 1.25 * np.pi
#: below this angle the rotation coefficients are evaluated by their series
SMALL = 0.3


def end_layout(dim):
    """``(trans, rot, width)``: columns of the translations and rotations of an
    element's (or segment's) ``2 width`` end values, in 2D ``[0, 1, 3, 4]``,
    ``[2, 5]``, 3 and in 3D ``[0, 1, 2, 6, 7, 8]``, ``[3, 4, 5, 9, 10, 11]``, 6."""
    if dim == 2:
        return [0, 1, 3, 4], [2, 5], 3
    return [0, 1, 2, 6, 7, 8], [3, 4, 5, 9, 10, 11], 6


def frame_dim(frame):
    """2 or 3: the dimension of a frame's reference vectors."""
    return frame.vectors.shape[1]


#: in 3D every factored tangent carries this times its material diagonal (:func:`regularised`)
NEUTRAL_SHIFT = 1e-12
#: a 3D stable mode keeping less than this fraction of its material stiffness is neutral
#: (:func:`regularised`), not near a critical point
NEUTRAL_MARGIN = 1e-8


def regularised(frame, K):
    """The tangent ``K`` (an :class:`~femnet.frame.assembly.ElementSystem` of ``frame``) to
    factor: in 2D ``K`` itself, in 3D ``K`` (CSR) plus :data:`NEUTRAL_SHIFT` times its
    material diagonal.  A buckled isotropic fibre in 3D has *neutral* modes: its bending
    plane turns about a symmetry axis of its supports and loads (a column buckled under
    an axial dead load) at no cost, a circle of equilibria, so the tangent is singular
    there; the potential is invariant along such a mode, so the residual is orthogonal
    to it and the shifted solve moves along it by rounding only, where the unshifted
    factor returns a step of any size (measured: a clamped column buckled at 1.5 P_E,
    one Newton step from its converged state to a relative residual of 0.23)."""
    if frame_dim(frame) == 2:
        return K
    M = K.csr()
    M.setdiag(M.diagonal() + NEUTRAL_SHIFT * frame.material_diagonal(K))
    return M


def translation_mask(frame):
    """(n_dof,) bool: the translation dofs of ``frame`` (2D or 3D)."""
    mask = np.zeros(frame.n_dof, bool)
    ed = frame.edofs[:, end_layout(frame_dim(frame))[0]]
    mask[ed[ed >= 0]] = True
    return mask


def frame_part(frame, rows, vectors, edofs, n_dof, d0=None, f=None, springs=True, follow=None):
    """A frame of the class of ``frame`` (2D or 3D) of its elements ``rows`` (their
    moduli, and in 3D torsion moduli and normals) with new ``vectors``, ``edofs``,
    ``n_dof``, imposed ``d0`` and loads ``f``; with ``frame``'s springs or none; in 2D
    with the follower forces ``follow`` (on the same dofs; 3D has none)."""
    if frame_dim(frame) == 3:
        if follow is not None:
            raise FemnetError("follower forces (pairs, cells, inclusions) are 2D only")
        return frame.part(rows, vectors, edofs, n_dof, d0=d0, f=f, springs=springs)
    return Frame(vectors, edofs, frame.mu[rows], frame.kappa[rows], n_dof, d0=d0, f=f,
                 spring_dofs=frame.spring_dofs if springs else None,
                 spring_k=frame.spring_k if springs else None, follow=follow)


# --- rotations ----------------------------------------------------------------------
def _series(coeffs, t2):
    out = np.zeros_like(t2)
    for c in coeffs[::-1]:
        out = out * t2 + c
    return out


_SINC = (1.0, -1 / 6, 1 / 120, -1 / 5040, 1 / 362880, -1 / 39916800, 1 / 6227020800)
_A = (1 / 2, -1 / 24, 1 / 720, -1 / 40320, 1 / 3628800, -1 / 479001600, 1 / 87178291200)
_B = (1 / 6, -1 / 120, 1 / 5040, -1 / 362880, 1 / 39916800, -1 / 6227020800, 1 / 1307674368000)
_AP = (-1 / 12, 1 / 180, -1 / 6720, 1 / 453600, -1 / 47900160, 1 / 7264857600, -1 / 1494484992000)
_BP = (-1 / 60, 1 / 1260, -1 / 60480, 1 / 4989600, -1 / 622702080, 1 / 108972864000, -1 / 25406244864000)
_H = (1.0, 1 / 6, 7 / 360, 31 / 15120, 127 / 604800, 73 / 3421440, 1414477 / 653837184000)
_HP = (-1 / 3, -2 / 15, -2 / 63, -4 / 675, -2 / 2079, -2764 / 19348875, -4 / 200475)
_HPP = (4 / 15, 6 / 35, 13 / 210, 1153 / 69300, 187619 / 50450400, 3325549 / 4540536000,
        121835513 / 926269344000)
_TINV = (1 / 12, 1 / 720, 1 / 30240, 1 / 1209600, 1 / 47900160, 691 / 1307674368000, 1 / 74724249600)


def _coefficients(th):
    """``(sin th/th, (1 - cos th)/th^2, (th - sin th)/th^3)`` and the derivatives of the
    last two over ``th``."""
    t2 = th * th
    small = th < SMALL
    s = np.where(small, 1.0, th)
    sn, cs = np.sin(s), np.cos(s)
    sinc = np.where(small, _series(_SINC, t2), sn / s)
    a = np.where(small, _series(_A, t2), (1 - cs) / s ** 2)
    b = np.where(small, _series(_B, t2), (s - sn) / s ** 3)
    ap = np.where(small, _series(_AP, t2), (s * sn - 2 + 2 * cs) / s ** 4)
    bp = np.where(small, _series(_BP, t2), ((1 - cs) * s - 3 * (s - sn)) / s ** 5)
    return sinc, a, b, ap, bp


def _c(x):
    return x[:, None]


def skew(v):
    """(k, 3, 3) ``[v]_x`` of (k, 3) vectors."""
    z = np.zeros(len(v))
    return np.stack([np.stack([z, -v[:, 2], v[:, 1]], 1), np.stack([v[:, 2], z, -v[:, 0]], 1),
                     np.stack([-v[:, 1], v[:, 0], z], 1)], 1)


def _outer(a, b):
    return a[:, :, None] * b[:, None, :]


def _dot(a, b):
    return np.einsum("ei,ei->e", a, b)


def _mv(M, v):
    return np.einsum("eij,ej->ei", M, v)


def _sym(M):
    return 0.5 * (M + np.swapaxes(M, -1, -2))


_I3 = np.eye(3)


def rotate_delta(psi, x):
    """``(exp(psi) - I) x`` (k, 3), without cancellation at small rotations."""
    sinc, a, _, _, _ = _coefficients(np.linalg.norm(psi, axis=1))
    px = np.cross(psi, x)
    return _c(sinc) * px + _c(a) * np.cross(psi, px)


def rotation_matrix(psi):
    """(k, 3, 3) ``exp([psi]_x)`` (Rodrigues)."""
    sinc, a, _, _, _ = _coefficients(np.linalg.norm(psi, axis=1))
    S = skew(psi)
    return _I3 + sinc[:, None, None] * S + a[:, None, None] * (S @ S)


def tangent_operator(psi):
    """(k, 3, 3) ``T(psi)``: the spin of ``exp(psi)`` is ``T(psi) dpsi``."""
    _, a, b, _, _ = _coefficients(np.linalg.norm(psi, axis=1))
    S = skew(psi)
    return _I3 + a[:, None, None] * S + b[:, None, None] * (S @ S)


def tangent_correction(psi, g):
    """(k, 3, 3) ``sym d(T(psi)^T g)/d psi`` at fixed ``g``: what the rotation-vector
    parametrisation adds to the tangent of a node with spin moment ``g``."""
    th = np.linalg.norm(psi, axis=1)
    _, a, b, ap, bp = _coefficients(th)
    pg = _dot(psi, g)
    M = -_c(ap)[:, :, None] * _outer(np.cross(psi, g), psi) \
        + _c(bp)[:, :, None] * _outer(psi * _c(pg) - g * _c(th * th), psi) \
        + _c(b)[:, :, None] * (pg[:, None, None] * _I3 + _outer(psi, g) - 2 * _outer(g, psi))
    return _sym(M)


def tangent_operator_inverse(phi):
    """(k, 3, 3) ``T(phi)^{-1} = I - [phi]_x/2 + (1 - (th/2) cot(th/2))/th^2 [phi]_x^2``."""
    th = np.linalg.norm(phi, axis=1)
    small = th < SMALL
    s = np.where(small, 1.0, th)
    c = np.where(small, _series(_TINV, th * th), (1 - 0.5 * s / np.tan(0.5 * s)) / s ** 2)
    S = skew(phi)
    return _I3 - 0.5 * S + c[:, None, None] * (S @ S)


def quaternion(psi):
    """(k, 4) unit quaternions ``(w, v)`` of rotation vectors."""
    th = np.linalg.norm(psi, axis=1)
    small = th < SMALL
    s = np.where(small, 1.0, th)
    f = np.where(small, _series((1 / 2, -1 / 48, 1 / 3840, -1 / 645120, 1 / 185794560), th * th),
                 np.sin(0.5 * s) / s)
    return np.column_stack([np.cos(0.5 * th), _c(f) * psi])


def quaternion_product(p, q):
    """(k, 4) ``p q``."""
    pw, pv, qw, qv = p[:, 0], p[:, 1:], q[:, 0], q[:, 1:]
    return np.column_stack([pw * qw - _dot(pv, qv), _c(pw) * qv + _c(qw) * pv + np.cross(pv, qv)])


def rotation_vector(q):
    """(k, 3) the rotation vectors of unit quaternions, of norm at most ``pi``."""
    q = np.where(q[:, :1] < 0, -q, q)
    w, v = q[:, 0], q[:, 1:]
    s = np.linalg.norm(v, axis=1)
    z = (s / np.maximum(w, 1e-300)) ** 2
    small = (s < 0.1 * w)
    ratio = np.where(small, _series((1.0, -1 / 3, 1 / 5, -1 / 7, 1 / 9, -1 / 11, 1 / 13, -1 / 15), z)
                     / np.maximum(w, 1e-300), np.arctan2(s, w) / np.where(small, 1.0, s))
    return _c(2.0 * ratio) * v


def nearest_branch(psi, ref):
    """``psi`` (k, 3) moved by a whole turn about its axis where that brings it closer
    to ``ref``: the representation of the same rotation nearest ``ref``."""
    th = np.linalg.norm(psi, axis=1)
    axis = psi / _c(np.where(th > 0, th, 1.0))
    best = psi.copy()
    for k in (-1.0, 1.0):
        cand = psi + k * 2 * np.pi * axis
        closer = np.linalg.norm(cand - ref, axis=1) < np.linalg.norm(best - ref, axis=1)
        best[closer] = cand[closer]
    return best


# --- the frame ----------------------------------------------------------------------
@dataclass
class Frame3D(Frame):
    """A 3D frame in element form (module text); the parameters of
    :class:`~femnet.nonlinear.corotational.Frame` with 3D shapes:

    ``vectors`` (e, 3); ``edofs`` (e, 12) of ``(ux, uy, uz, psi_x, psi_y, psi_z)_a,
    (...)_b`` (-1 fixed); ``d0`` (e, 12); ``spring_dofs`` (s, 6) the two rotation
    vectors ``(i, j)`` a spring joins (-1: fixed at 0); ``kappa_t`` (e,) the torsion
    modulus (None: :data:`~femnet.frame.elements.KAPPA_T_RATIO` ``kappa``);
    ``normals`` (e, 3) the reference normal of each element (None: that of
    :func:`~femnet.frame.elements.local_frames`; any choice gives the same frame).
    """

    kappa_t: np.ndarray | None = None
    normals: np.ndarray | None = None
    _rotations: np.ndarray = field(init=False, repr=False)   #: (k, 3) free rotation vectors

    def __post_init__(self):
        if self.kappa_t is None:
            self.kappa_t = KAPPA_T_RATIO * np.asarray(self.kappa, dtype=float)
        normalise_frame(self, 3, ("mu", "kappa", "kappa_t"))
        t0 = self.vectors / self.l0[:, None]
        nrm = local_frames(t0, self.normals)[:, 1]
        self.normals = nrm
        slots = np.flatnonzero(self.edofs.ravel() >= 0)
        self._free = (slots, self.edofs.ravel()[slots])
        self._padded = np.where(self.edofs >= 0, self.edofs, self.n_dof)
        rot = np.concatenate([self.edofs[:, 3:6], self.edofs[:, 9:12]])
        self._rotations = np.unique(rot[(rot >= 0).all(axis=1)], axis=0)

    @classmethod
    def from_model(cls, model, d0=None, f=None):
        """The frame of a compiled 3D :class:`~femnet.frame.response.FrameModel` (its
        spins removed as the linear solve removes them; springs per pair of rotation
        vectors); ``d0`` (m, 12), ``f`` (n_dof,) at load factor 1."""
        net, dofs = model.geometry, model.dofs
        if dofs.mid is not None:
            raise FemnetError("the nonlinear frame uses condensed segments (no explicit midpoints)")
        springs, k = None, None
        if dofs.n_springs:
            pairs = dofs.springs.reshape(-1, 3, 2)
            springs = np.concatenate([pairs[:, :, 0], pairs[:, :, 1]], axis=1)
            k = dofs.spring_k.reshape(-1, 3)[:, 0]
        return cls(net.segment_vectors(), dofs.elem, net.mu, net.kappa, dofs.n_dof, d0=d0, f=f,
                   spring_dofs=springs, spring_k=k, kappa_t=getattr(net, "kappa_t", None))

    def part(self, rows, vectors, edofs, n_dof, d0=None, f=None, springs=True):
        """A frame of the elements ``rows`` of this one (their moduli and normals) with
        new ``vectors``, ``edofs``, ``n_dof``, ``d0``, ``f``; this frame's springs or none."""
        return Frame3D(vectors, edofs, self.mu[rows], self.kappa[rows], n_dof, d0=d0, f=f,
                       spring_dofs=self.spring_dofs if springs else None,
                       spring_k=self.spring_k if springs else None, kappa_t=self.kappa_t[rows],
                       normals=self.normals[rows])

    def rewrap(self, x, *others):
        """``x`` (and every array of ``others`` alike, e.g. the previous state of a
        secant predictor) with each free rotation vector of ``x`` longer than
        :data:`REWRAP` replaced by the equivalent one ``psi (1 - 2 pi / |psi|)`` (the
        same rotation; ``T(psi)`` is singular at ``2 pi``).  Returns the arrays, the
        inputs where nothing changed."""
        r = self._rotations
        if not len(r):
            return (x, *others)
        th = np.linalg.norm(np.asarray(x)[r], axis=1)
        long = th > REWRAP
        if not long.any():
            return (x, *others)
        out = []
        for y in (x, *others):
            if y is None:
                out.append(None)
                continue
            y = np.array(y, dtype=float)
            p = y[r[long]]
            n = np.linalg.norm(p, axis=1)
            y[r[long]] = p * _c(1.0 - 2.0 * np.pi / np.where(n > 0, n, 1.0))
            out.append(y)
        return tuple(out)

    def shape_at(self, st, e, xi):
        """``(u (k, 3), psi (k, 3))`` at the fractions ``xi`` (k,) along the elements ``e``
        (k,) of the state ``st``, on their deformed shapes: the chord, the Hermite cubic
        of the end slopes ``b x r1`` across it, the bending rotation interpolated by the
        cubic's slope and the twist linearly, ``R(xi) = exp(b(xi)) exp(xi phi r1) exp(-b_a)
        R_a``; ``psi`` on the branch nearest ``psi_a`` (the 2D ``map_state`` in a plane)."""
        r1, l, phi = st.r1[e], st.l[e], st.phi[e]
        ba, bb = st.A["b"][e], st.B["b"][e]
        x1 = xi[:, None]
        w = _c(l) * (np.cross(ba, r1) * x1 * (1 - x1) ** 2 - np.cross(bb, r1) * x1 ** 2 * (1 - x1))
        u = st.d[e, 0:3] + x1 * (st.v[e] - self.vectors[e]) + w
        b = ba * (1 - x1) * (1 - 3 * x1) + bb * x1 * (3 * x1 - 2)
        psi_a = st.d[e, 3:6]
        q = quaternion_product(quaternion(b), quaternion(x1 * _c(phi) * r1))
        q = quaternion_product(quaternion_product(q, quaternion(-ba)), quaternion(psi_a))
        return u, nearest_branch(rotation_vector(q), psi_a)

    # -- kinematics ---------------------------------------------------------------------
    def state(self, x, lam):
        """Element (and spring) kinematics and local forces at ``(x, lam)``: an
        :class:`ElementState3D`."""
        d = self.end_values(x, lam)
        st = ElementState3D(d)
        v0, l0 = self.vectors, self.l0
        t0 = v0 / l0[:, None]
        du = d[:, 6:9] - d[:, 0:3]
        v = v0 + du
        l = np.linalg.norm(v, axis=1)
        if np.any(l <= 1e-12 * l0) or not np.all(np.isfinite(l)):
            raise FemnetError("an element collapsed to zero length (load step far too large)")
        ext = (2.0 * _dot(v0, du) + _dot(du, du)) / (l + l0)
        r1 = v / l[:, None]
        dr = (du - t0 * ext[:, None]) / l[:, None]                  # r1 - t0, from du
        n1 = self.normals
        ends = []
        for psi in (d[:, 3:6], d[:, 9:12]):
            dt, dp = rotate_delta(psi, t0), rotate_delta(psi, n1)
            k = np.cross(t0, dt) + np.cross(dr, t0) + np.cross(dr, dt)       # r1 x t
            one_c = 0.5 * _dot(dr - dt, dr - dt)                              # 1 - r1.t
            c = 1.0 - one_c
            sn = np.linalg.norm(k, axis=1)
            th = np.arctan2(sn, c)
            if np.any(th > np.pi - 1e-6):
                raise FemnetError("an element end turned back onto its chord (load step far too large)")
            h, hp, hpp = _bend_coefficients(th, sn)
            rp = _dot(t0, dp) + _dot(dr, n1) + _dot(dr, dp)                   # r1 . p
            dpt = dp - _c(rp / (1.0 + c)) * (r1 + t0 + dt)                  # p~ - n1
            ends.append(dict(t=t0 + dt, k=k, c=c, th=th, h=h, hp=hp, hpp=hpp, b=_c(h) * k, dpt=dpt,
                             T=tangent_operator(psi)))
        A, B = ends
        cr = np.cross(n1, B["dpt"]) + np.cross(A["dpt"], n1) + np.cross(A["dpt"], B["dpt"])
        S = _dot(r1, cr)
        C = 1.0 + _dot(n1, B["dpt"]) + _dot(A["dpt"], n1) + _dot(A["dpt"], B["dpt"])
        ba, bb = A["b"], B["b"]
        # the transported twist, less half the rotation the two bending rotations make
        # about the chord (consistent to O(h^4), not O(h^2): module text)
        phi = np.arctan2(S, C) + 0.5 * _dot(r1, np.cross(ba, bb))
        ext_f = ext + l0 / 30.0 * (2.0 * _dot(ba, ba) - _dot(ba, bb) + 2.0 * _dot(bb, bb))
        N = self.mu / l0 * ext_f
        kb = self.kappa / l0
        bow = N * l0 / 30.0
        A["m"] = _c(kb) * (4.0 * ba + 2.0 * bb) + _c(bow) * (4.0 * ba - bb)
        B["m"] = _c(kb) * (2.0 * ba + 4.0 * bb) + _c(bow) * (4.0 * bb - ba)
        torque = self.kappa_t / l0 * phi
        # dW/db: bending, and the twist through its correction
        A["mt"] = A["m"] + _c(0.5 * torque) * np.cross(bb, r1)
        B["mt"] = B["m"] + _c(0.5 * torque) * np.cross(r1, ba)
        for E in (A, B):
            E["a"] = (E["t"] + r1) / _c(1.0 + E["c"])                 # twist's spin gradient
            E["kt"] = np.cross(E["t"], r1) / _c(1.0 + E["c"])
            tau = _dot(E["mt"], E["k"])
            E["tau"] = tau
            E["g_r1"] = _c(E["hp"] * tau) * E["t"] + _c(E["h"]) * np.cross(E["t"], E["mt"])
            E["g_t"] = _c(E["hp"] * tau) * r1 + _c(E["h"]) * np.cross(E["mt"], r1)
        P = _I3 - _outer(r1, r1)
        g_chi = _c(0.5 * torque) * np.cross(ba, bb)             # the correction's own r1 gradient
        g_r1 = A["g_r1"] + B["g_r1"] + g_chi
        g_du = _c(N) * r1 + (g_r1 - r1 * _c(_dot(r1, g_r1))) / _c(l) + _c(torque / l) * (A["kt"] - B["kt"])
        g_wa = np.cross(A["t"], A["g_t"]) - _c(torque) * A["a"]
        g_wb = np.cross(B["t"], B["g_t"]) + _c(torque) * B["a"]
        st.__dict__.update(v=v, l=l, r1=r1, P=P, ext=ext_f, N=N, phi=phi, torque=torque, A=A, B=B,
                           g_du=g_du, g_wa=g_wa, g_wb=g_wb, g_chi=g_chi)
        self._spring_state(st, x)
        return st

    def _spring_state(self, st, x):
        """Relative rotations of the springs at ``x``."""
        s = len(self.spring_k)
        st.springs = None
        if not s:
            return
        xs = np.append(np.asarray(x, float), 0.0)[np.where(self.spring_dofs >= 0, self.spring_dofs, self.n_dof)]
        pi, pj = xs[:, :3], xs[:, 3:]
        qi, qj = quaternion(pi), quaternion(pj)
        qj_inv = qj * np.array([1.0, -1.0, -1.0, -1.0])
        qij = quaternion_product(qi, qj_inv)
        phi = rotation_vector(qij)
        st.springs = dict(phi=phi, Ti=tangent_operator(pi), Tj=tangent_operator(pj), psi_i=pi, psi_j=pj,
                          Rij=rotation_matrix(phi), Tinv=tangent_operator_inverse(phi))

    def element_forces(self, st):
        """(e, 12) element internal forces (the gradient of the element energy in the
        dofs: forces, and moments conjugate to the rotation vectors)."""
        fa = _mv(np.swapaxes(st.A["T"], 1, 2), st.g_wa)
        fb = _mv(np.swapaxes(st.B["T"], 1, 2), st.g_wb)
        return np.concatenate([-st.g_du, fa, st.g_du, fb], axis=1)

    def end_moments(self, st):
        """(e, 2, 3) the moments (spin conjugates, global axes) on the element's ends."""
        return np.stack([st.g_wa, st.g_wb], axis=1)

    def energies(self, st, x=None):
        """``(stretch (e,), bend (e,), springs (s,))``; ``bend`` includes the twist
        (:meth:`twist_energy`), so that every sum over the three is the stored energy."""
        stretch = 0.5 * st.N * st.ext
        ba, bb = st.A["b"], st.B["b"]
        bend = 2.0 * self.kappa / self.l0 * (_dot(ba, ba) + _dot(ba, bb) + _dot(bb, bb))
        return stretch, bend + self.twist_energy(st), self._spring_energy3(st)

    def twist_energy(self, st):
        """(e,) the torsion energy ``kappa_t phi^2 / (2 l0)``."""
        return 0.5 * st.torque * st.phi

    def _spring_energy3(self, st):
        """(3 s,) per spring and component of its relative rotation vector (the layout of
        the linear solve's springs, one per component; their sum is exact)."""
        if st.springs is None:
            return np.zeros(0)
        return (0.5 * self.spring_k[:, None] * st.springs["phi"] ** 2).ravel()

    def internal_force(self, x, st):
        """(n_dof,) internal force vector (elements and springs)."""
        fi = self.scatter(self.element_forces(st))
        if st.springs is not None:
            sp = st.springs
            g = self.spring_k[:, None] * sp["phi"]
            fs = np.concatenate([_mv(np.swapaxes(sp["Ti"], 1, 2), g), -_mv(np.swapaxes(sp["Tj"], 1, 2), g)], 1)
            ok = self.spring_dofs >= 0
            fi += np.bincount(self.spring_dofs[ok], fs[ok], minlength=self.n_dof)
        return fi

    # -- tangent --------------------------------------------------------------------------
    def _jacobian(self, st):
        """(e, 8, 9) ``dy/d(du, w_a, w_b)`` of ``y = (l, b_a (3), b_b (3), phi)`` and the
        bending terms' second derivatives."""
        e = len(self.l0)
        l, r1, P = st.l, st.r1, st.P
        Pl = P / l[:, None, None]
        J = np.zeros((e, 8, 9))
        J[:, 0, :3] = r1
        for E, rows, cols in ((st.A, slice(1, 4), slice(3, 6)), (st.B, slice(4, 7), slice(6, 9))):
            tx, r1x = skew(E["t"]), skew(r1)
            db_dr1 = E["hp"][:, None, None] * _outer(E["k"], E["t"]) - E["h"][:, None, None] * tx
            db_dt = E["hp"][:, None, None] * _outer(E["k"], r1) + E["h"][:, None, None] * r1x
            J[:, rows, :3] = db_dr1 @ Pl
            J[:, rows, cols] = -(db_dt @ tx)
        J[:, 7, :3] = (st.A["kt"] - st.B["kt"]) / l[:, None]
        J[:, 7, 3:6] = -st.A["a"]
        J[:, 7, 6:9] = st.B["a"]
        ba, bb = st.A["b"], st.B["b"]                   # the twist's correction r1.(b_a x b_b)/2
        J[:, 7] += 0.5 * (np.einsum("ei,eij->ej", np.cross(bb, r1), J[:, 1:4])
                          + np.einsum("ei,eij->ej", np.cross(r1, ba), J[:, 4:7]))
        J[:, 7, :3] += 0.5 * _mv(Pl, np.cross(ba, bb))
        return J

    def _geometric_spin(self, st, J):
        """(e, 9, 9) ``sum_j (dW/dy_j) d^2 y_j`` in ``(du, w_a, w_b)`` (exponential
        coordinates of the spins at the state; ``J`` from :meth:`_jacobian`)."""
        e = len(self.l0)
        l, r1, P = st.l, st.r1, st.P
        il = (1.0 / l)[:, None, None]
        Pl = P * il
        G = np.zeros((e, 9, 9))
        G[:, :3, :3] += st.N[:, None, None] * Pl

        def hr1(g):                      # d^2 (g . r1(v)) / dv^2
            pg = g - r1 * _c(_dot(r1, g))
            return -(il ** 2) * (_outer(pg, r1) + _outer(r1, pg) + _dot(r1, g)[:, None, None] * P)
        for E, cols in ((st.A, slice(3, 6)), (st.B, slice(6, 9))):
            t, m, h, hp, hpp, tau = E["t"], E["mt"], E["h"], E["hp"], E["hpp"], E["tau"]
            tx = skew(t)
            tm, mr = np.cross(t, m), np.cross(m, r1)
            w2, w1, w0 = (hpp * tau)[:, None, None], hp[:, None, None], h[:, None, None]
            H11 = w2 * _outer(t, t) + w1 * (_outer(t, tm) + _outer(tm, t))
            Htt = w2 * _outer(r1, r1) + w1 * (_outer(r1, mr) + _outer(mr, r1))
            H1t = _outer(t, _c(hpp * tau) * r1 + _c(hp) * mr) + (hp * tau)[:, None, None] * _I3 \
                + w1 * _outer(tm, r1) - w0 * skew(m)
            gt = E["g_t"]
            G[:, :3, :3] += Pl @ H11 @ Pl + hr1(E["g_r1"])
            Hvw = -(Pl @ H1t @ tx)
            G[:, :3, cols] += Hvw
            G[:, cols, :3] += np.swapaxes(Hvw, 1, 2)
            G[:, cols, cols] += -(tx @ Htt @ tx) + _sym(_outer(t, gt)) - _dot(gt, t)[:, None, None] * _I3
        # the twist: the derivative of its spin gradient, symmetrised
        D = np.zeros((e, 9, 9))
        g_r1 = st.A["kt"] - st.B["kt"]
        dk1 = []
        for E, cols, sign in ((st.A, slice(3, 6), -1.0), (st.B, slice(6, 9), 1.0)):
            t, a, kt = E["t"], E["a"], E["kt"]
            inv = (1.0 / (1.0 + E["c"]))[:, None, None]
            tx = skew(t)
            da_dt = (_I3 - _outer(a, r1)) * inv
            da_dr1 = (_I3 - _outer(a, t)) * inv
            dk_dt = (-skew(r1) - _outer(kt, r1)) * inv
            dk1.append((tx - _outer(kt, t)) * inv)
            D[:, cols, cols] = -sign * (da_dt @ tx)
            D[:, cols, :3] = sign * (da_dr1 @ Pl)
            D[:, :3, cols] = sign * (Pl @ dk_dt @ tx)
        D[:, :3, :3] = Pl @ (dk1[0] - dk1[1]) @ Pl + hr1(g_r1)
        G += st.torque[:, None, None] * _sym(D)
        # the correction r1.(b_a x b_b)/2: its explicit r1 dependence and its cross terms
        G[:, :3, :3] += hr1(st.g_chi)
        Ja, Jb = J[:, 1:4], J[:, 4:7]
        Jr = np.zeros_like(Ja)
        Jr[:, :, :3] = Pl
        X = np.swapaxes(Ja, 1, 2) @ (-0.5 * skew(r1)) @ Jb + np.swapaxes(Ja, 1, 2) @ (0.5 * skew(st.B["b"])) @ Jr \
            + np.swapaxes(Jb, 1, 2) @ (-0.5 * skew(st.A["b"])) @ Jr
        G += st.torque[:, None, None] * (X + np.swapaxes(X, 1, 2))
        return G

    def tangent(self, st, material_only=False, clip=False):
        """Consistent tangent (or its material part) as an
        :class:`~femnet.frame.assembly.ElementSystem` of signed rank-one terms
        (module text); ``clip=True`` drops the negative weights (a positive
        semi-definite approximation, as in 2D)."""
        e = len(self.l0)
        J = self._jacobian(st)
        bow = st.N * self.l0 / 30.0
        kb = self.kappa / self.l0
        ba, bb = st.A["b"], st.B["b"]
        wa, wb = (self.l0 / 30.0)[:, None] * (4 * ba - bb), (self.l0 / 30.0)[:, None] * (4 * bb - ba)
        rows = np.zeros((e, MATERIAL_TERMS, 9))
        rows[:, 0] = J[:, 0] + np.einsum("ei,eij->ej", wa, J[:, 1:4]) + np.einsum("ei,eij->ej", wb, J[:, 4:7])
        rows[:, 1:4] = (J[:, 1:4] + J[:, 4:7]) / np.sqrt(2.0)
        rows[:, 4:7] = (J[:, 1:4] - J[:, 4:7]) / np.sqrt(2.0)
        rows[:, 7] = J[:, 7]
        M = np.zeros((e, 9, 9))                       # (du, w_a, w_b) from (du, psi_a, psi_b)
        M[:, :3, :3] = _I3
        M[:, 3:6, 3:6], M[:, 6:9, 6:9] = st.A["T"], st.B["T"]
        rows = rows @ M
        one = np.ones(e)
        if material_only:
            k = np.column_stack([self.mu / self.l0, *(3 * [6.0 * kb]), *(3 * [2.0 * kb]), self.kappa_t / self.l0])
            F9, kk = rows, k
        else:
            k = np.column_stack([self.mu / self.l0 * one, *(3 * [6.0 * kb + 3.0 * bow]),
                                 *(3 * [2.0 * kb + 5.0 * bow]), self.kappa_t / self.l0])
            G = np.swapaxes(M, 1, 2) @ self._geometric_spin(st, J) @ M
            G[:, 3:6, 3:6] += tangent_correction(st.d[:, 3:6], st.g_wa)
            G[:, 6:9, 6:9] += tangent_correction(st.d[:, 9:12], st.g_wb)
            vals, vecs = np.linalg.eigh(_sym(G))
            F9 = np.concatenate([rows, np.swapaxes(vecs, 1, 2)], axis=1)
            kk = np.concatenate([k, vals], axis=1)
        F = np.concatenate([-F9[:, :, :3], F9[:, :, 3:6], F9[:, :, :3], F9[:, :, 6:9]], axis=2)
        edofs, t, lengths = self.edofs, st.r1, st.l
        if len(self.spring_k):
            Fs, ks = self._spring_terms(st, material_only, F.shape[1])
            F, kk = np.concatenate([F, Fs]), np.concatenate([kk, ks])
            sd = np.full((len(self.spring_k), 12), -1, np.int64)
            sd[:, 3:6], sd[:, 9:12] = self.spring_dofs[:, :3], self.spring_dofs[:, 3:]
            edofs = np.concatenate([edofs, sd])
            t = np.concatenate([t, np.tile([1.0, 0.0, 0.0], (len(sd), 1))])
            lengths = np.concatenate([lengths, np.ones(len(sd))])
        if clip:
            kk = np.maximum(kk, 0.0)
        return ElementSystem(F, kk, t, lengths, edofs, self.n_dof)

    def _spring_terms(self, st, material_only, R):
        """(s, R, 12) factors and (s, R) weights of the springs: 3 material rows
        ``T(phi)^{-1} [T_i, -R_ij T_j]`` (weight ``k``), then 6 geometric eigenpairs."""
        sp = st.springs
        s = len(self.spring_k)
        k = self.spring_k
        Tinv, Rij, Ti, Tj = sp["Tinv"], sp["Rij"], sp["Ti"], sp["Tj"]
        Js = np.concatenate([Tinv, -(Tinv @ Rij)], axis=2)            # (s, 3, 6) in spins
        F6 = np.zeros((s, R, 6))
        kk = np.zeros((s, R))
        Mt = np.zeros((s, 6, 6))
        Mt[:, :3, :3], Mt[:, 3:, 3:] = Ti, Tj
        F6[:, :3] = Js @ Mt
        kk[:, :3] = k[:, None]
        if not material_only:
            H = k[:, None, None] * (_sym(np.concatenate([Js, -Js], axis=1)) - np.swapaxes(Js, 1, 2) @ Js)
            G = np.swapaxes(Mt, 1, 2) @ H @ Mt
            g = k[:, None] * sp["phi"]
            G[:, :3, :3] += tangent_correction(sp["psi_i"], g)
            G[:, 3:, 3:] += tangent_correction(sp["psi_j"], -g)
            vals, vecs = np.linalg.eigh(_sym(G))
            F6[:, MATERIAL_TERMS:MATERIAL_TERMS + 6] = np.swapaxes(vecs, 1, 2)
            kk[:, MATERIAL_TERMS:MATERIAL_TERMS + 6] = vals
        F = np.zeros((s, R, 12))
        F[:, :, 3:6], F[:, :, 9:12] = F6[:, :, :3], F6[:, :, 3:]
        return F, kk

    def material_diagonal(self, K):
        """(n_dof,) diagonal of the material part of the tangent ``K`` (from
        :meth:`tangent`, full or clipped): its first 8 rows with the material weights."""
        e = len(self.l0)
        kb = self.kappa / self.l0
        k = np.zeros((len(K.F), MATERIAL_TERMS))
        k[:e] = np.column_stack([self.mu / self.l0, *(3 * [6.0 * kb]), *(3 * [2.0 * kb]), self.kappa_t / self.l0])
        k[e:, :3] = self.spring_k[:, None]
        d = np.einsum("er,eri->ei", k, K.F[:, :MATERIAL_TERMS] ** 2)
        ok = K.edofs >= 0
        return np.bincount(K.edofs[ok], d[ok], minlength=self.n_dof)

    def max_local_rotation(self, st, dx):
        """Largest change of a bending rotation ``b_a, b_b`` or of the twist under the
        (linearised) increment ``dx``."""
        dd = self.gather(dx)
        z = np.concatenate([dd[:, 6:9] - dd[:, 0:3], _mv(st.A["T"], dd[:, 3:6]), _mv(st.B["T"], dd[:, 9:12])], 1)
        dy = _mv(self._jacobian(st), z)
        return float(max(np.linalg.norm(dy[:, 1:4], axis=1).max(initial=0.0),
                         np.linalg.norm(dy[:, 4:7], axis=1).max(initial=0.0), np.abs(dy[:, 7]).max(initial=0.0)))

    def residual_floor(self, x, st, lam):
        """(n_dof,) rounding floor of the residual per dof (force units), as in 2D: ``eps``
        times the magnitudes every local deformation is a difference of (the chord
        ``eps (|u_a| + |u_b| + l0)``, the end rotations ``eps (|psi| + th)`` more),
        through the local stiffnesses, summed in magnitude per dof, plus ``eps`` times
        :meth:`force_scale`."""
        eps = np.finfo(float).eps
        d = st.d
        du_err = eps * (np.abs(d[:, 0:3]).sum(axis=1) + np.abs(d[:, 6:9]).sum(axis=1) + self.l0)
        ta_err = eps * (np.linalg.norm(d[:, 3:6], axis=1) + st.A["th"]) + du_err / self.l0
        tb_err = eps * (np.linalg.norm(d[:, 9:12], axis=1) + st.B["th"]) + du_err / self.l0
        kb = self.kappa / self.l0
        bow = np.abs(st.N) * self.l0 / 30.0
        ba, bb = st.A["b"], st.B["b"]
        wa = self.l0 / 30.0 * np.linalg.norm(4 * ba - bb, axis=1)
        wb = self.l0 / 30.0 * np.linalg.norm(4 * bb - ba, axis=1)
        dN = self.mu / self.l0 * (du_err + wa * ta_err + wb * tb_err)
        dT = self.kappa_t / self.l0 * (ta_err + tb_err)
        dMa = kb * (4.0 * ta_err + 2.0 * tb_err) + bow * (4.0 * ta_err + tb_err) + wa * dN + dT
        dMb = kb * (2.0 * ta_err + 4.0 * tb_err) + bow * (ta_err + 4.0 * tb_err) + wb * dN + dT
        dt = dN + (dMa + dMb) / st.l
        err = np.column_stack([dt, dt, dt, dMa, dMa, dMa, dt, dt, dt, dMb, dMb, dMb])
        floor = self.scatter(err) + eps * self.force_scale(st, lam)
        if len(self.spring_k):
            sd = self.spring_dofs
            th = np.append(np.asarray(x, float), 0.0)[np.where(sd >= 0, sd, self.n_dof)]
            m = eps * self.spring_k * np.abs(th).sum(axis=1)
            ok = sd >= 0
            floor += np.bincount(sd[ok], np.repeat(m[:, None], 6, axis=1)[ok], minlength=self.n_dof)
        return floor


def _bend_coefficients(th, sn):
    """``h = th / sin th`` and its first two derivatives in ``c = cos th``."""
    small = th < SMALL
    s = np.where(small, 1.0, th)
    sn_ = np.where(small, 1.0, np.sin(s))
    cs = np.cos(s)
    t2 = th * th
    h = np.where(small, _series(_H, t2), s / sn_)
    q = sn_ - s * cs
    hp = np.where(small, _series(_HP, t2), -q / sn_ ** 3)
    hpp = np.where(small, _series(_HPP, t2), (s * sn_ ** 2 - 3.0 * cs * q) / sn_ ** 5)
    return h, hp, hpp


class ElementState3D:
    """Element kinematics and local forces of a :class:`Frame3D` state.

    ``d`` (e, 12) end values, ``v`` (e, 3) current chord, ``l`` its length, ``r1`` its
    direction, ``ext`` the fibre extension ``e_f``, ``N = mu e_f / l0`` the axial force
    (tension > 0), ``phi`` the twist and ``torque = kappa_t phi / l0``; ``A``, ``B``
    per end: ``t`` the end tangent, ``b`` the bending rotation (vector), ``m`` its
    local moment ``dW/db``, ``th`` its angle; ``g_du``, ``g_wa``, ``g_wb`` the
    element's force on the chord and its spin moments on the ends; ``springs`` the
    relative rotations of the springs (None: none); ``follow`` None (3D has no follower
    forces).
    """

    follow = None

    def __init__(self, d):
        self.d = d
