r"""Corotational (geometrically exact in 2D) Euler-Bernoulli beam-bar elements.

Each element ``a -> b`` with reference vector ``v0`` (length ``l0``, periodic
shift included) and end values ``d = (ux, uy, theta)_a, (ux, uy, theta)_b``
(global axes, ``theta = dw/ds`` as in :mod:`femnet.frame.elements`) is split
into a rigid motion and a small local deformation (Crisfield 1991, ch. 7):

* current chord ``v = v0 + u_b - u_a``, length ``l``, rigid rotation
  ``alpha = angle(v0 -> v)``;
* local extension ``e = l - l0`` and end rotations ``t_a = theta_a - alpha``,
  ``t_b = theta_b - alpha`` (relative to the chord).  ``alpha`` is known only
  modulo ``2 pi``; it is taken on the branch nearest the mean end rotation
  ``(theta_a + theta_b)/2``, so ``t_a, t_b`` are continuous until the
  *mean* ``(t_a + t_b)/2`` reaches ``+-pi`` (a reversed segment).  Wrapping
  ``t_a`` and ``t_b`` separately to (-pi, pi] made the energy jump where one
  end of a strongly buckled segment passed ``|t| = pi`` (measured: L/l_c =
  29.1, box 3, gamma = 0.30 has 42 of 10888 segments with an end beyond 2.5
  rad, C-shaped, mean 0.6-1.4 rad; the shear minimisation stalled at such a
  jump, the potential rising by 1e-5 for every step along a descent
  direction).

The local energy is that of a Hermite beam-column (Crisfield 1991, sec. 7.4,
the "shallow arch" corotational element): bending
``kappa/(2 l0) [t_a t_b] [[4, 2], [2, 4]] [t_a t_b]^T`` of the cubic with zero
transverse end displacement relative to the chord, and stretching
``mu/(2 l0) e_f^2`` of the *fibre* extension

.. math::

    e_f = e + l_0 \beta, \qquad
    \beta = \tfrac{1}{30} (2 t_a^2 - t_a t_b + 2 t_b^2)
          = \tfrac{1}{2 l_0} \int_0^{l_0} \phi'^2 \, ds,

the chord extension ``e = l - l0`` plus the arc length the bowed cubic
``phi`` adds to its chord.  The axial force ``N = mu e_f / l0`` therefore
acts on the bending inside the element: the local tangent carries the
consistent beam-column geometric stiffness ``N l0/30 [[4, -1], [-1, 4]]`` on
``(t_a, t_b)``, so a compressed element bows and buckles between its ends
(one element pinned-pinned at ``12 kappa / l^2 = 1.216 P_E``, the
Euler load converging as ``h^4`` under subdivision,
:mod:`femnet.nonlinear.segments`; without the term a segment could only
buckle through the rotation of chords, ``O(h^2)``, and a single element per
segment never).  Rigid motions of any size cost nothing and at zero
displacement the tangent is the linear frame of
:mod:`femnet.frame.elements` exactly.  With local forces
``q = (N, M_a, M_b) = dW/d(e, t_a, t_b)`` (``M_a = kappa/l0 (4 t_a + 2 t_b)
+ N l0 (4 t_a - t_b)/30``) and ``B = d(e, t_a, t_b)/dd``

.. math::

    f_e = B^T q, \qquad
    K_e = B^T D B + \frac{N}{l} z z^T + \frac{M_a + M_b}{l^2} (r z^T + z r^T),

``D = d q / d(e, t_a, t_b) = mu/l0 w w^T + kappa/l0 [[4, 2], [2, 4]] + N l0/30
[[4, -1], [-1, 4]]`` (on the rotations) with ``w = (1, l0 (4 t_a - t_b)/30,
l0 (4 t_b - t_a)/30)``, ``r = (-c, -s, 0, c, s, 0)``, ``z = (s, -c, 0, -s, c,
0)`` with ``(c, s)`` the current chord direction: the consistent (symmetric)
tangent.  It is kept in the rank-one element form of
:class:`femnet.frame.assembly.ElementSystem` (six terms per element, the
geometric ones with signed weights), so products, diagonals and COO
triplets for CHOLMOD come from the same code as the linear solve.

Rotational springs ``k (theta_i - theta_j)^2 / 2`` between rotation dofs
(welded or elastic crosslinks) are linear in the dofs (rotations add in 2D)
and enter as extra rank-one elements.

Follower forces (:class:`FollowerForces`): force pairs acting along the
current line between two nodes and the radial pulls of inclusions, with the
potential ``lam Phi`` (:class:`FollowerForces` has it and its derivation).
Their gradient joins the internal force, their Hessian the tangent (rank-one
terms on the nodes' translations, ``lam F / d (I - e e^T)`` of a pair: one
term in 2D), so the tangent stays symmetric and the stability analysis of
the frame holds with them.

A model is a :class:`Frame` of plain arrays (reference vectors, ``edofs``,
per-element ``mu``, ``kappa``, springs, imposed end displacements ``d0`` and
dead loads ``f`` at load factor 1, follower forces): element end values are
``gather(x) + lam d0``, dead loads ``lam f``.
"""

from dataclasses import dataclass, field

import numpy as np

from femnet.errors import FemnetError
from femnet.frame.assembly import ElementSystem, scatter

#: local bending stiffness of the chord-relative Hermite beam (times kappa / l0)
_BEND = np.array([[4.0, 2.0], [2.0, 4.0]])


def normalise_frame(frame, dim, moduli=("mu", "kappa")):
    """Arrays of a :class:`Frame` (``dim`` 2) or a 3D frame (``dim`` 3) in their shapes,
    ``l0`` set, and checked: elements, finite non-zero vectors, moduli ``mu > 0`` and
    the others in ``moduli`` (and the springs') ``>= 0``, dof numbers in range."""
    w, sw = (3, 2) if dim == 2 else (6, 6)      # end values per end, spring dofs
    frame.vectors = np.asarray(frame.vectors, dtype=float).reshape(-1, dim)
    e = len(frame.vectors)
    frame.edofs = np.asarray(frame.edofs, dtype=np.int64).reshape(e, 2 * w)
    for name in moduli:
        setattr(frame, name, np.broadcast_to(np.asarray(getattr(frame, name), dtype=float), (e,)).copy())
    frame.n_dof = int(frame.n_dof)
    frame.l0 = np.hypot(frame.vectors[:, 0], frame.vectors[:, 1]) if dim == 2 else \
        np.linalg.norm(frame.vectors, axis=1)
    frame.d0 = np.zeros((e, 2 * w)) if frame.d0 is None else np.asarray(frame.d0, float).reshape(e, 2 * w)
    frame.f = np.zeros(frame.n_dof) if frame.f is None else np.asarray(frame.f, float).reshape(frame.n_dof)
    sd = np.zeros((0, sw), np.int64) if frame.spring_dofs is None else frame.spring_dofs
    frame.spring_dofs = np.asarray(sd, dtype=np.int64).reshape(-1, sw)
    sk = np.zeros(0) if frame.spring_k is None else frame.spring_k
    frame.spring_k = np.broadcast_to(np.asarray(sk, float), (len(frame.spring_dofs),)).copy()
    if e == 0:
        raise FemnetError("frame has no elements")
    if not np.all(np.isfinite(frame.vectors)) or np.any(frame.l0 <= 0):
        raise FemnetError("frame elements need finite, non-zero reference vectors")
    if np.any(frame.mu <= 0) or any(np.any(getattr(frame, m) < 0) for m in moduli[1:]) \
            or np.any(frame.spring_k < 0):
        raise FemnetError("frame moduli must be mu > 0, " + ", ".join(f"{m} >= 0" for m in moduli[1:])
                          + ", k_theta >= 0")
    if np.any(frame.edofs >= frame.n_dof) or np.any(frame.edofs < -1) \
            or np.any(frame.spring_dofs >= frame.n_dof) or np.any(frame.spring_dofs < -1):
        raise FemnetError("frame dof numbers out of range")


@dataclass
class Frame:
    """A frame in element form, independent of how it was built.

    Parameters
    ----------
    vectors : (e, 2) reference element vectors ``a -> b`` (periodic shift included)
    edofs : (e, 6) global dofs of ``(ux, uy, theta)_a, (ux, uy, theta)_b``; -1 fixed
    mu, kappa : (e,) stretching and bending moduli (scalars are broadcast)
    n_dof : number of free dofs
    d0 : (e, 6) imposed end displacements at load factor 1 (prescribed
        supports, periodic image shifts); None: none
    f : (n_dof,) dead loads at load factor 1; None: none
    spring_dofs : (s, 2) rotation dofs ``(i, j)`` of rotational springs (-1: fixed at 0)
    spring_k : (s,) spring constants ``k_theta``
    follow : :class:`FollowerForces` at load factor 1 (pairs, inclusion pulls); None: none
    """

    vectors: np.ndarray
    edofs: np.ndarray
    mu: np.ndarray
    kappa: np.ndarray
    n_dof: int
    d0: np.ndarray | None = None
    f: np.ndarray | None = None
    spring_dofs: np.ndarray | None = None
    spring_k: np.ndarray | None = None
    follow: "FollowerForces | None" = None
    l0: np.ndarray = field(init=False, repr=False)
    _free: tuple = field(init=False, repr=False)      #: (free slots of edofs.ravel(), their dofs)
    _padded: np.ndarray = field(init=False, repr=False)   #: edofs, fixed (-1) -> n_dof

    def __post_init__(self):
        normalise_frame(self, 2)
        fd = self.follow.dofs() if self.follow is not None else np.zeros(0, np.int64)
        if np.any(fd >= self.n_dof) or np.any(fd < -1):
            raise FemnetError("frame dof numbers out of range")
        if self.follow is not None and not len(self.follow):
            self.follow = None
        slots = np.flatnonzero(self.edofs.ravel() >= 0)
        self._free = (slots, self.edofs.ravel()[slots])
        self._padded = np.where(self.edofs >= 0, self.edofs, self.n_dof)

    def gather(self, x):
        """(e, 6) element values of the dof vector ``x`` (fixed dofs 0)."""
        return np.append(np.asarray(x, dtype=float), 0.0)[self._padded]

    def scatter(self, values):
        """(n_dof,) sum of the element vectors ``values`` (e, 6) onto the free dofs:
        :func:`~femnet.frame.assembly.scatter` of ``edofs`` (the same sums, in the same
        order) with the free slots found once (15x faster at 9000 elements)."""
        slots, dofs = self._free
        return np.bincount(dofs, values.reshape(-1)[slots], minlength=self.n_dof)

    @classmethod
    def from_model(cls, model, d0=None, f=None, follow=None):
        """The frame of a compiled :class:`~femnet.frame.response.FrameModel`
        (a network or problem; condensed midpoints only; the rotational springs
        of welded / spring crosslinks included); ``d0`` (m, 6) imposed end
        displacements, ``f`` (n_dof,) nodal loads and ``follow``
        (:class:`FollowerForces`) at load factor 1."""
        net, dofs = model.geometry, model.dofs
        if dofs.mid is not None:
            raise FemnetError("the nonlinear frame uses condensed segments (no explicit midpoints)")
        return cls(net.segment_vectors(), dofs.elem, net.mu, net.kappa, dofs.n_dof, d0=d0, f=f,
                   spring_dofs=dofs.springs, spring_k=dofs.spring_k, follow=follow)

    # -- element kinematics -------------------------------------------------
    def end_values(self, x, lam):
        """(e, 6) element end values ``gather(x) + lam d0`` (fixed dofs 0)."""
        return self.gather(x) + lam * self.d0

    def state(self, x, lam):
        """Element kinematics and local forces at ``(x, lam)``: a :class:`ElementState`."""
        d = self.end_values(x, lam)
        du = d[:, 3:5] - d[:, 0:2]
        v = self.vectors + du
        l = np.hypot(v[:, 0], v[:, 1])
        if np.any(l <= 1e-12 * self.l0) or not np.all(np.isfinite(l)):
            raise FemnetError("an element collapsed to zero length (load step far too large)")
        c, s = v[:, 0] / l, v[:, 1] / l
        v0 = self.vectors
        # extension without cancellation: (l^2 - l0^2) / (l + l0)
        ext = (2.0 * np.einsum("ei,ei->e", v0, du) + np.einsum("ei,ei->e", du, du)) / (l + self.l0)
        # chord rotation from du, not v = v0 + du (which rounds du away at small strain)
        alpha = np.arctan2(v0[:, 0] * du[:, 1] - v0[:, 1] * du[:, 0],
                           self.l0 ** 2 + np.einsum("ei,ei->e", v0, du))
        mean = 0.5 * (d[:, 2] + d[:, 5])
        alpha = mean - wrap_angle(mean - alpha)          # the branch nearest the end rotations
        ta = d[:, 2] - alpha
        tb = d[:, 5] - alpha
        # fibre extension: chord extension plus the arc length of the bowed cubic
        ext_f = ext + self.l0 / 30.0 * (2.0 * ta * ta - ta * tb + 2.0 * tb * tb)
        N = self.mu / self.l0 * ext_f
        kb = self.kappa / self.l0
        Ma = kb * (4.0 * ta + 2.0 * tb) + N * self.l0 / 30.0 * (4.0 * ta - tb)
        Mb = kb * (2.0 * ta + 4.0 * tb) + N * self.l0 / 30.0 * (4.0 * tb - ta)
        follow = self.follow.state(x, lam) if self.follow is not None else None
        return ElementState(d, v, l, c, s, ext_f, ta, tb, N, Ma, Mb, follow)

    def _rz(self, st):
        zero = np.zeros_like(st.c)
        r = np.column_stack([-st.c, -st.s, zero, st.c, st.s, zero])
        z = np.column_stack([st.s, -st.c, zero, -st.s, st.c, zero])
        return r, z

    def element_forces(self, st):
        """(e, 6) element internal forces ``B^T q`` (global axes)."""
        r, z = self._rz(st)
        fe = r * st.N[:, None] - z * ((st.Ma + st.Mb) / st.l)[:, None]
        fe[:, 2] += st.Ma
        fe[:, 5] += st.Mb
        return fe

    # -- energies, forces, tangent ------------------------------------------
    def energies(self, st, x=None):
        """``(stretch (e,), bend (e,), springs (s,))`` stored energies."""
        stretch = 0.5 * st.N * st.ext
        bend = 0.5 * self.kappa / self.l0 * (4.0 * st.ta ** 2 + 4.0 * st.ta * st.tb + 4.0 * st.tb ** 2)
        return stretch, bend, self._spring_energy(x)

    def _spring_theta(self, x):
        th = np.where(self.spring_dofs >= 0, np.asarray(x)[np.maximum(self.spring_dofs, 0)], 0.0)
        return th[:, 0] - th[:, 1]

    def _spring_energy(self, x):
        if x is None or not len(self.spring_k):
            return np.zeros(len(self.spring_k))
        return 0.5 * self.spring_k * self._spring_theta(x) ** 2

    def internal_force(self, x, st):
        """(n_dof,) internal force vector (elements and springs), plus the gradient of
        the follower forces' potential."""
        fi = self.scatter(self.element_forces(st))
        if len(self.spring_k):
            m = self.spring_k * self._spring_theta(x)
            fi += scatter(self.spring_dofs, np.column_stack([m, -m]), self.n_dof)
        if st.follow is not None:
            fi += self.follow.scatter(st.follow, self.n_dof, st.follow.lam)
        return fi

    def follower_energy(self, st):
        """``lam Phi``, the follower forces' potential at ``st`` (0 without them)."""
        return st.follow.lam * self.follow.potential(st.follow) if st.follow is not None else 0.0

    def energy(self, x, lam, st=None):
        """Total potential ``W_int + lam Phi - lam f.x`` (``lam Phi`` the follower
        forces') and the ``ElementState``."""
        st = self.state(x, lam) if st is None else st
        s, b, k = self.energies(st, x)
        return float(s.sum() + b.sum() + k.sum() - lam * self.f @ x) + self.follower_energy(st), st

    def residual(self, x, lam, st=None):
        """``(R = f_int - lam f, ElementState)``."""
        st = self.state(x, lam) if st is None else st
        return self.internal_force(x, st) - lam * self.f, st

    def tangent(self, st, material_only=False, clip=False):
        """Consistent tangent (or its material part) as an
        :class:`~femnet.frame.assembly.ElementSystem` of signed rank-one terms.

        ``clip=True`` drops the negative geometric terms (compressed chords,
        destabilising end moments): a positive semi-definite approximation of
        the tangent that still carries the stabilising tension."""
        r, z = self._rz(st)
        e = len(r)
        ba = -z / st.l[:, None]
        bb = ba.copy()
        ba[:, 2] += 1.0
        bb[:, 5] += 1.0
        kb = self.kappa / self.l0
        # stretching along w = d e_f / d(e, t_a, t_b); bending plus the beam-column
        # term N l0/30 [[4, -1], [-1, 4]] on the symmetric / antisymmetric rotations
        wa = (self.l0 / 30.0 * (4.0 * st.ta - st.tb))[:, None]
        wb = (self.l0 / 30.0 * (4.0 * st.tb - st.ta))[:, None]
        rows = [r + wa * ba + wb * bb, (ba + bb) / np.sqrt(2.0), (ba - bb) / np.sqrt(2.0)]
        if material_only:
            ks = [self.mu / self.l0, 6.0 * kb, 2.0 * kb]
        else:
            g = (st.Ma + st.Mb) / st.l ** 2
            bow = st.N * self.l0 / 30.0
            ks = [self.mu / self.l0, 6.0 * kb + 3.0 * bow, 2.0 * kb + 5.0 * bow]
            rows += [z, (r + z) / np.sqrt(2.0), (r - z) / np.sqrt(2.0)]
            geo = [st.N / st.l, g, -g]
            ks += geo
            if clip:
                ks = [np.maximum(k, 0.0) for k in ks]
        F = np.stack(rows, axis=1)
        k = np.column_stack(ks)
        edofs = self.edofs
        if len(self.spring_k):
            ns, nr = len(self.spring_k), F.shape[1]
            Fs = np.zeros((ns, nr, 6))
            Fs[:, 0, 2], Fs[:, 0, 5] = 1.0, -1.0
            ksp = np.zeros((ns, nr))
            ksp[:, 0] = self.spring_k
            sd = np.full((ns, 6), -1, np.int64)
            sd[:, 2], sd[:, 5] = self.spring_dofs[:, 0], self.spring_dofs[:, 1]
            F, k, edofs = np.concatenate([F, Fs]), np.concatenate([k, ksp]), np.concatenate([edofs, sd])
        if st.follow is not None and not material_only:
            Ff, kf = self.follow.terms(st.follow, F.shape[1])
            if clip:
                kf = np.maximum(kf, 0.0)
            F, k, edofs = np.concatenate([F, Ff]), np.concatenate([k, kf]), np.concatenate([edofs, self.follow.edofs])
        t = np.column_stack([np.concatenate([st.c, np.ones(len(edofs) - e)]),
                             np.concatenate([st.s, np.zeros(len(edofs) - e)])])
        lengths = np.concatenate([st.l, np.ones(len(edofs) - e)])
        return ElementSystem(F, k, t, lengths, edofs, self.n_dof)

    def material_diagonal(self, K):
        """(n_dof,) diagonal of the material part of the tangent ``K`` (from
        :meth:`tangent`, full or clipped): ``tangent(st, material_only=True).diagonal()``
        without building that system again (its rows are the first three of
        ``K``'s, its weights ``mu/l0, 6 kappa/l0, 2 kappa/l0`` and the springs; the
        follower terms after them are no material)."""
        e = len(self.l0)
        kb = self.kappa / self.l0
        k = np.zeros((len(K.F), 3))
        k[:e] = np.column_stack([self.mu / self.l0, 6.0 * kb, 2.0 * kb])
        k[e:e + len(self.spring_k), 0] = self.spring_k
        d = np.einsum("er,eri->ei", k, K.F[:, :3] ** 2)
        ok = K.edofs >= 0
        return np.bincount(K.edofs[ok], d[ok], minlength=self.n_dof)

    def imposed_coupling(self, K):
        """``(b, c)`` of the imposed end displacements ``d0`` in the tangent ``K``
        (from :meth:`tangent`): ``b = sum_e P_e^T K_e d0_e`` (n_dof,), the rate
        ``d f_int / d lam`` at fixed ``x``, and ``c = sum_e d0_e^T K_e d0_e``."""
        e = len(self.d0)
        p0 = np.einsum("erj,ej->er", K.F[:e], self.d0)                  # (e, r)
        c = float(np.sum(K.k[:e] * p0 ** 2))
        b = self.scatter(np.einsum("er,er,erj->ej", p0, K.k[:e], K.F[:e]))
        return b, c

    def load_rate(self, st, K=None):
        """``q = -dR/dlam`` at fixed ``x`` (n_dof,): the dead loads less the rate of the
        imposed end displacements' forces and of the follower forces' gradient
        (``dPhi/du + H d0``, ``H`` their Hessian; ``K`` the tangent at ``st``, built
        if None)."""
        K = self.tangent(st) if K is None else K
        b, _ = self.imposed_coupling(K)
        q = self.f - b
        if st.follow is not None:
            Ff, kf = self.follow.terms(st.follow, 4)
            hd = np.einsum("er,eri->ei", kf * np.einsum("erj,ej->er", Ff, self.follow.d0), Ff)
            q = q - self.follow.scatter(st.follow, self.n_dof) - scatter(self.follow.edofs, hd, self.n_dof)
        return q

    def load_power(self, st):
        """``dW/dlam`` at fixed ``x`` of ``W = W_int + lam Phi``: ``sum_e f_e . d0_e``
        plus ``Phi + lam dPhi/dlam`` of the follower forces (the power of the
        imposed displacements and follower forces along a path, besides the dead
        loads' ``lam f . dx``)."""
        p = float(np.einsum("ei,ei->", self.element_forces(st), self.d0))
        if st.follow is not None:
            p += self.follow.potential(st.follow) + st.follow.lam * self.follow.rate(st.follow)
        return p

    def max_local_rotation(self, st, dx):
        """Largest change of a chord-relative end rotation ``t_a, t_b`` under the
        (linearised) increment ``dx``: ``|dtheta - z.dd / l|``."""
        dd = self.gather(dx)
        _, z = self._rz(st)
        dalpha = np.einsum("ei,ei->e", z, dd) / st.l
        return float(max(np.abs(dd[:, 2] - dalpha).max(initial=0.0),
                         np.abs(dd[:, 5] - dalpha).max(initial=0.0)))

    def residual_floor(self, x, st, lam):
        """(n_dof,) rounding floor of the residual per dof (force units): what the
        residual of an exact equilibrium can round to in double precision.

        The local deformations are differences of end values (``du = u_b - u_a``,
        ``t = theta - alpha``), so each carries an absolute rounding error of
        ``eps`` times the magnitudes of the values it is formed from: ``eps
        (|u_a| + |u_b| + l0)`` for the chord increment (hence ``eps (...) /
        l0`` for the chord rotation), ``eps (|theta| + |alpha|)`` more for the
        end rotations.  Through the local stiffnesses (``mu / l0`` along ``w``,
        ``kappa / l0 [[4, 2], [2, 4]]`` and the bowing term ``|N| l0 / 30
        [[4, 1], [1, 4]]``) these are force errors ``dN`` and end-moment
        errors ``dM_a, dM_b``; they enter the translation dofs as ``dN + (dM_a +
        dM_b) / l`` and the rotations as ``dM``, summed in magnitude per dof,
        plus ``eps`` times :meth:`force_scale` for the summation itself (and
        ``eps k (|theta_i| + |theta_j|)`` for the rotational springs).  With
        large rigid motions (a sheared box moves its filaments by ~gamma box
        while a segment is ~l_c long) this floor lies far above ``eps``.
        """
        eps = np.finfo(float).eps
        d = st.d
        du_err = eps * (np.abs(d[:, 0:2]).sum(axis=1) + np.abs(d[:, 3:5]).sum(axis=1) + self.l0)
        alpha_abs = np.abs(d[:, 2] - st.ta)
        ta_err = eps * (np.abs(d[:, 2]) + alpha_abs) + du_err / self.l0
        tb_err = eps * (np.abs(d[:, 5]) + np.abs(d[:, 5] - st.tb)) + du_err / self.l0
        kb = self.kappa / self.l0
        # the bowing term: N l0/30 [[4, -1], [-1, 4]] on the rotation errors, and
        # their effect on N through w (d e_f / d t)
        bow = np.abs(st.N) * self.l0 / 30.0
        wa, wb = self.l0 / 30.0 * np.abs(4.0 * st.ta - st.tb), self.l0 / 30.0 * np.abs(4.0 * st.tb - st.ta)
        dN = self.mu / self.l0 * (du_err + wa * ta_err + wb * tb_err)
        dMa = kb * (4.0 * ta_err + 2.0 * tb_err) + bow * (4.0 * ta_err + tb_err) + wa * dN
        dMb = kb * (2.0 * ta_err + 4.0 * tb_err) + bow * (ta_err + 4.0 * tb_err) + wb * dN
        dt = dN + (dMa + dMb) / st.l
        err = np.column_stack([dt, dt, dMa, dt, dt, dMb])
        floor = self.scatter(err) + eps * self.force_scale(st, lam)
        if st.follow is not None:
            floor += self.follow.floor(st.follow, x, self.n_dof)
        if len(self.spring_k):
            th = np.where(self.spring_dofs >= 0, np.asarray(x)[np.maximum(self.spring_dofs, 0)], 0.0)
            m = eps * self.spring_k * np.abs(th).sum(axis=1)
            floor += scatter(self.spring_dofs, np.column_stack([m, m]), self.n_dof)
        return floor

    def force_scale(self, st, lam):
        """(n_dof,) sum of the magnitudes of every force entering each dof, the
        yardstick of the relative residual."""
        a = self.scatter(np.abs(self.element_forces(st))) + np.abs(lam * self.f)
        if st.follow is not None:
            a += self.follow.scatter(st.follow, self.n_dof, abs(lam), magnitude=True)
        return a


@dataclass
class ElementState:
    """Element kinematics and local forces (all (e,) unless noted).

    ``d`` (e, 6) end values, ``v`` (e, 2) current chord, ``l`` its length,
    ``(c, s)`` its direction, ``ext`` the fibre extension ``e_f = l - l0 +
    l0 beta`` (chord extension plus the bow's excess arc length), ``ta, tb``
    end rotations relative to the chord, ``N = mu e_f / l0`` axial force
    (tension > 0), ``Ma, Mb`` end moments (bending plus ``N`` times the bow).  The transverse (shear) force is ``-(Ma + Mb) / l``.
    ``follow`` the :class:`FollowerState` of the frame's follower forces (None: none).
    """

    d: np.ndarray
    v: np.ndarray
    l: np.ndarray
    c: np.ndarray
    s: np.ndarray
    ext: np.ndarray
    ta: np.ndarray
    tb: np.ndarray
    N: np.ndarray
    Ma: np.ndarray
    Mb: np.ndarray
    follow: "FollowerState | None" = None

    @property
    def shear(self):
        return -(self.Ma + self.Mb) / self.l


def wrap_angle(a):
    """Angles wrapped to (-pi, pi]."""
    return np.arctan2(np.sin(a), np.cos(a))


#: a radial pull's node this close to its group's centre (relative to the group's radius)
#: feels no force and adds no stiffness (its direction is undefined there)
_AT_CENTRE = 1e-12


@dataclass
class FollowerForces:
    r"""Forces that follow the nodes, with a potential: force pairs and inclusion pulls.

    Translations ``u`` of a node are its dofs plus ``lam d0`` where given
    (``d0`` the imposed translation of a supported node at load factor 1, a
    periodic image's strain shift); ``-1`` dofs are fixed.

    *Pair* ``p`` between nodes ``i`` and ``j``: current vector ``v = v0 + u_j
    - u_i`` (``v0`` the reference vector ``x_j - x_i``), length ``d = |v|``,
    ``e = v / d``; potential ``lam F (d - d0)`` (``d0 = |v0|``), so node ``j``
    feels ``-lam F e`` and node ``i`` ``+lam F e``: ``F > 0`` pulls them
    together along the current line.  Its Hessian is ``lam F / d (I - e
    e^T)`` on ``u_j - u_i``, in 2D the one rank-one term ``lam F / d n n^T``
    (``n`` normal to ``e``): a contractile pair stiffens the transverse
    motion like a string in tension, an extensile one softens it.

    *Group* ``g`` (an inclusion pulling by force) of ``n`` nodes with reference
    vectors ``r0_i = x_i - c`` from its centre ``c``: the pull of a node towards
    a fixed ``c`` less the group's mean pull (the linear solve's load) is not
    conservative once the nodes move (the Jacobian of the mean term, ``(F /
    n) (I - e_k e_k^T) / r_k`` in row ``i``, column ``k``, is not symmetric).
    Here the centre moves with the group's mean translation, ``r_i = r0_i +
    u_i - mean_g(u)``: potential ``lam F sum_i (|r_i| - |r0_i|)``, whose
    gradient is the pull towards the current centre less the group's mean
    pull, ``-lam F (e_i - mean_g e)`` (no net force at any state; at the
    reference state exactly the linear solve's load).  Its Hessian ``J B J``
    (``B_i = lam F / |r_i| n_i n_i^T``, ``J`` the centring projector) couples
    every two nodes of a group: it is kept as one 4 x 4 block per pair of
    nodes (``n (n - 1) / 2`` of them; ``D_i / (n - 1)`` on the diagonal,
    ``D_i = (1 - 2 / n) B_i + S / n^2``, ``S = sum B``, and ``S / n^2 - (B_a +
    B_b) / n`` off it), each as four rank-one terms by its eigenvectors.

    Parameters
    ----------
    pair_dofs : (k, 4) dofs ``(ux_i, uy_i, ux_j, uy_j)``
    pair_vectors : (k, 2) ``v0``
    pair_force : (k,) ``F`` (> 0 contractile)
    pair_d0 : (k, 4) imposed translations of ``i`` and ``j`` at load factor 1 (None: 0)
    radial_dofs : (p, 2) translation dofs of the groups' nodes
    radial_vectors : (p, 2) ``r0``
    radial_group : (p,) group of each node (0 .. q - 1, every group at least two nodes)
    radial_force : (q,) ``F`` of each group (> 0 inwards)
    radial_d0 : (p, 2) imposed translations at load factor 1 (None: 0)
    """

    pair_dofs: np.ndarray
    pair_vectors: np.ndarray
    pair_force: np.ndarray
    pair_d0: np.ndarray | None = None
    radial_dofs: np.ndarray | None = None
    radial_vectors: np.ndarray | None = None
    radial_group: np.ndarray | None = None
    radial_force: np.ndarray | None = None
    radial_d0: np.ndarray | None = None

    def __post_init__(self):
        self.pair_dofs = np.asarray(self.pair_dofs, np.int64).reshape(-1, 4)
        k = len(self.pair_dofs)
        self.pair_vectors = np.asarray(self.pair_vectors, float).reshape(k, 2)
        self.pair_force = np.broadcast_to(np.asarray(self.pair_force, float), (k,)).copy()
        self.pair_d0 = np.zeros((k, 4)) if self.pair_d0 is None else np.asarray(self.pair_d0, float).reshape(k, 4)
        self.radial_dofs = np.zeros((0, 2), np.int64) if self.radial_dofs is None else \
            np.asarray(self.radial_dofs, np.int64).reshape(-1, 2)
        p = len(self.radial_dofs)
        self.radial_vectors = np.zeros((0, 2)) if self.radial_vectors is None else \
            np.asarray(self.radial_vectors, float).reshape(p, 2)
        self.radial_group = np.zeros(0, np.int64) if self.radial_group is None else \
            np.asarray(self.radial_group, np.int64).reshape(p)
        self.radial_force = np.zeros(0) if self.radial_force is None else \
            np.asarray(self.radial_force, float).reshape(-1)
        self.radial_d0 = np.zeros((p, 2)) if self.radial_d0 is None else np.asarray(self.radial_d0, float).reshape(p, 2)
        q = len(self.radial_force)
        self.pair_length0 = np.hypot(self.pair_vectors[:, 0], self.pair_vectors[:, 1])
        self.radial_length0 = np.hypot(self.radial_vectors[:, 0], self.radial_vectors[:, 1])
        count = np.bincount(self.radial_group, minlength=q) if p else np.zeros(q, np.int64)
        if not (np.all(np.isfinite(self.pair_vectors)) and np.all(self.pair_length0 > 0)
                and np.all(np.isfinite(self.pair_force)) and np.all(np.isfinite(self.radial_vectors))
                and np.all(np.isfinite(self.radial_force))):
            raise FemnetError("follower forces need finite forces and pairs of distinct points")
        if p and (self.radial_group.min() < 0 or self.radial_group.max() >= q) or np.any(count < 2):
            raise FemnetError("every group of radial pulls needs two nodes at least")
        self.count = count
        # every pair of nodes of a group: the blocks of its Hessian (class text)
        a, b = [], []
        for g in range(q):
            idx = np.flatnonzero(self.radial_group == g)
            i, j = np.triu_indices(len(idx), 1)
            a.append(idx[i])
            b.append(idx[j])
        self.block_a = np.concatenate(a) if a else np.zeros(0, np.int64)
        self.block_b = np.concatenate(b) if b else np.zeros(0, np.int64)
        none = np.full((len(self.block_a), 1), -1, np.int64)
        pd = self.pair_dofs
        minus = np.full((k, 1), -1, np.int64)
        #: (k + P, 6) dofs of the pseudo-elements the tangent's follower terms sit on
        self.edofs = np.vstack([np.hstack([pd[:, :2], minus, pd[:, 2:], minus]),
                                np.hstack([self.radial_dofs[self.block_a], none,
                                           self.radial_dofs[self.block_b], none])])
        z = np.zeros((k, 1))
        zb = np.zeros((len(self.block_a), 1))
        #: (k + P, 6) their imposed translations at load factor 1
        self.d0 = np.vstack([np.hstack([self.pair_d0[:, :2], z, self.pair_d0[:, 2:], z]),
                             np.hstack([self.radial_d0[self.block_a], zb, self.radial_d0[self.block_b], zb])])

    @classmethod
    def empty(cls):
        return cls(np.zeros((0, 4), np.int64), np.zeros((0, 2)), np.zeros(0))

    def __len__(self):
        return len(self.pair_force) + len(self.radial_force)

    def dofs(self):
        """All dof numbers they use (-1 included)."""
        return np.concatenate([self.pair_dofs.ravel(), self.radial_dofs.ravel()])

    def _translations(self, x, lam, dofs, d0):
        xp = np.append(np.asarray(x, float), 0.0)
        return xp[np.where(dofs >= 0, dofs, len(xp) - 1)] + lam * d0

    def state(self, x, lam):
        """The :class:`FollowerState` at ``(x, lam)``."""
        u = self._translations(x, lam, self.pair_dofs, self.pair_d0)
        w = u[:, 2:] - u[:, :2]
        v = self.pair_vectors + w
        d = np.hypot(v[:, 0], v[:, 1])
        if np.any(d <= 1e-12 * self.pair_length0) or not np.all(np.isfinite(d)):
            raise FemnetError("the two nodes of a force pair met (load step far too large)")
        e = v / d[:, None] if len(d) else v
        q = len(self.radial_force)
        ur = self._translations(x, lam, self.radial_dofs, self.radial_d0)
        g = self.radial_group
        mean = np.column_stack([np.bincount(g, ur[:, c], minlength=q) for c in range(2)]) / \
            np.maximum(self.count, 1)[:, None] if q else np.zeros((0, 2))
        wr = ur - mean[g]
        r = self.radial_vectors + wr
        rho = np.hypot(r[:, 0], r[:, 1])
        size = np.bincount(g, self.radial_length0, minlength=q)[g] if q else rho
        near = rho <= _AT_CENTRE * size
        er = np.divide(r, rho[:, None], out=np.zeros_like(r), where=~near[:, None])
        emean = np.column_stack([np.bincount(g, er[:, c], minlength=q) for c in range(2)]) / \
            np.maximum(self.count, 1)[:, None] if q else np.zeros((0, 2))
        return FollowerState(float(lam), v, w, d, e, r, wr, rho, er, emean, near)

    def potential(self, fs):
        """``Phi`` (the potential is ``lam Phi``); the length changes without cancellation,
        ``d - d0 = (2 v0 . w + w . w) / (d + d0)`` with ``w = v - v0`` (at small strain the
        difference of the lengths rounds to ``eps / strain`` of itself, and a
        minimisation cannot descend below that noise)."""
        def change(v0, w, l0, l):
            return (2.0 * np.einsum("ij,ij->i", v0, w) + np.einsum("ij,ij->i", w, w)) / (l + l0)
        return float(np.sum(self.pair_force * change(self.pair_vectors, fs.w, self.pair_length0, fs.d))
                     + np.sum(self.radial_force[self.radial_group]
                              * change(self.radial_vectors, fs.wr, self.radial_length0, fs.rho)))

    def gradients(self, fs):
        """``(pairs (k, 4), radial (p, 2))``: ``dPhi/du`` on the pairs' and the groups' dofs."""
        gp = self.pair_force[:, None] * np.hstack([-fs.e, fs.e])
        g = self.radial_group
        gr = self.radial_force[g][:, None] * (fs.er - fs.emean[g])
        return gp, gr

    def scatter(self, fs, n_dof, scale=1.0, magnitude=False):
        """(n_dof,) ``scale dPhi/du`` on the free dofs (``magnitude``: of its absolute values)."""
        gp, gr = self.gradients(fs)
        out = np.zeros(n_dof)
        for dofs, vals in ((self.pair_dofs, gp), (self.radial_dofs, gr)):
            vals = np.abs(vals) if magnitude else vals
            ok = dofs >= 0
            out += np.bincount(dofs[ok], scale * vals[ok], minlength=n_dof)
        return out

    def rate(self, fs):
        """``dPhi/dlam`` at fixed dofs: ``dPhi/du . d0``."""
        gp, gr = self.gradients(fs)
        return float(np.sum(gp * self.pair_d0) + np.sum(gr * self.radial_d0))

    def floor(self, fs, x, n_dof):
        """(n_dof,) rounding floor of their forces per dof: ``eps`` times the magnitudes
        the current vectors are differences of, through ``lam F / d`` (the transverse
        stiffness), plus ``eps`` times the forces."""
        eps = np.finfo(float).eps
        up = np.abs(self._translations(x, fs.lam, self.pair_dofs, self.pair_d0))
        dv = eps * (up[:, :2].sum(axis=1) + up[:, 2:].sum(axis=1) + self.pair_length0)
        tp = abs(fs.lam) * np.abs(self.pair_force) * (eps + dv / fs.d)
        ur = np.abs(self._translations(x, fs.lam, self.radial_dofs, self.radial_d0)).sum(axis=1)
        rho = np.where(fs.near, np.inf, fs.rho)
        tr = abs(fs.lam) * np.abs(self.radial_force[self.radial_group]) * \
            eps * (1.0 + (ur + self.radial_length0) / rho)
        out = np.zeros(n_dof)
        for dofs, t in ((self.pair_dofs, np.repeat(tp[:, None], 4, axis=1)),
                        (self.radial_dofs, np.repeat(tr[:, None], 2, axis=1))):
            ok = dofs >= 0
            out += np.bincount(dofs[ok], t[ok], minlength=n_dof)
        return out

    def terms(self, fs, rows):
        """``(F (k + P, rows, 6), k (k + P, rows))``: the Hessian of ``lam Phi`` as signed
        rank-one terms on :attr:`edofs` (class text)."""
        lam = fs.lam
        k, P = len(self.pair_force), len(self.block_a)
        F = np.zeros((k + P, rows, 6))
        w = np.zeros((k + P, rows))
        n = np.column_stack([-fs.e[:, 1], fs.e[:, 0]]) if k else np.zeros((0, 2))
        F[:k, 0, 0:2], F[:k, 0, 3:5] = -n, n
        w[:k, 0] = lam * self.pair_force / fs.d
        if P:
            g = self.radial_group
            nr = np.column_stack([-fs.er[:, 1], fs.er[:, 0]])
            wr = np.divide(lam * self.radial_force[g], fs.rho, out=np.zeros_like(fs.rho), where=~fs.near)
            B = wr[:, None, None] * nr[:, :, None] * nr[:, None, :]               # (p, 2, 2)
            q = len(self.radial_force)
            S = np.stack([np.stack([np.bincount(g, B[:, r, c], minlength=q) for c in range(2)], axis=1)
                          for r in range(2)], axis=1)                                 # (q, 2, 2)
            cnt = self.count.astype(float)
            a, b = self.block_a, self.block_b
            gb = g[a]
            m = cnt[gb][:, None, None]
            Sn = S[gb] / m ** 2

            def diag(i):
                return ((1.0 - 2.0 / m) * B[i] + Sn) / (m - 1.0)
            block = np.zeros((P, 4, 4))
            block[:, :2, :2], block[:, 2:, 2:] = diag(a), diag(b)
            off = Sn - (B[a] + B[b]) / m
            block[:, :2, 2:], block[:, 2:, :2] = off, off
            vals, vecs = np.linalg.eigh(block)
            F[k:, :4][:, :, [0, 1, 3, 4]] = np.swapaxes(vecs, 1, 2)
            w[k:, :4] = vals
        return F, w


@dataclass
class FollowerState:
    """The follower forces at one state: ``lam``; pairs: ``v`` (k, 2) current vectors,
    ``w`` their changes (formed from the translations, not as ``v - v0``), ``d``
    their lengths, ``e`` unit vectors; groups: ``r`` (p, 2) vectors from the current
    centre, ``wr`` their changes, ``rho`` their lengths, ``er`` unit vectors (0 at the
    centre), ``emean`` (q, 2) their group means, ``near`` (p,) nodes at the centre."""

    lam: float
    v: np.ndarray
    w: np.ndarray
    d: np.ndarray
    e: np.ndarray
    r: np.ndarray
    wr: np.ndarray
    rho: np.ndarray
    er: np.ndarray
    emean: np.ndarray
    near: np.ndarray
