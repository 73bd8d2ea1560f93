r"""Periodic simple-cubic and FCC lattices of straight fibres, with bond dilution.

Both lattices fill the periodic box ``[n a]^3`` (``a`` the cubic cell side).

``simple_cubic(n, a)``
    ``n^3`` sites ``a (i, j, k)``, bonds to the ``+x, +y, +z`` neighbours
    (``3 n^3`` bonds of length ``a``, every site a crosslink of 3 lines).
``fcc(n, a)``
    ``4 n^3`` sites (the cubic cell's corners and face centres), bonds to the
    12 nearest neighbours at distance ``a/sqrt(2)`` along the six ``<110>``
    directions (``24 n^3`` bonds, every site on 6 lines).

Fibres
------
``fibres="lines"`` (default): every straight line of bonds is one fibre, so a
fibre is continuous (its own rotation, bending) through the sites it passes
and crosslinked to the other lines there -- the diluted-lattice fibre model
(Broedersz, Mao, Lubensky & MacKintosh, Nat. Phys. 7, 983 (2011)).  An intact
line wraps the box and closes on itself (a ring of ``n`` resp. ``2 n``
segments through the periodic shifts); a diluted line falls apart into
fibres, one per run of consecutive kept bonds.  ``fibres="bonds"``: every
bond is its own fibre, the bond-diluted network of rigidity percolation
(with hinged joints a central-force network: bending never acts).

Dilution keeps every bond independently with probability ``p`` (one
``rng.random`` draw per bond, in bond order).  ``prune=True`` then removes
dangling ends (nodes with one bond, repeatedly) and clusters that do not wrap
the box (winding rank < 3 for ``wrap="all"``, as for random rods,
:mod:`femnet.network.rods3d`).  Segments run ``a -> b`` along ``+t`` of their
line.  ``l_c`` is the bond length, ``L`` the box side (bookkeeping).

Closed-form moduli of the undiluted lattices: :func:`simple_cubic_moduli` (hinged,
welded, spring) and :func:`fcc_moduli` (hinged).
"""

import math

import numpy as np

from femnet.errors import FemnetError, NoSpanningClusterError
from femnet.network.disc import as_generator, check_positive
from femnet.network.model3d import Network3D, azimuth
from femnet.network.rods3d import wrapping_clusters, WRAP3
from femnet.frame.graph import component_labels, strip_dangling

FIBRES = ("lines", "bonds")
JOINTS = ("hinged", "welded", "spring")


def _sc_bonds(n):
    """Sites (n^3, 3) in cells, bonds (3 n^3,) as (site, site, shift, line, pos, family)."""
    i, j, k = np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij")
    i, j, k = i.ravel(), j.ravel(), k.ravel()
    sites = np.column_stack([i, j, k]).astype(float)
    idx = lambda x, y, z: (x % n) * n * n + (y % n) * n + z % n  # noqa: E731
    s = idx(i, j, k)
    a, b, sh, line, pos, fam = [], [], [], [], [], []
    for f, (di, dj, dk) in enumerate(np.eye(3, dtype=int)):
        a.append(s)
        b.append(idx(i + di, j + dj, k + dk))
        sh.append(np.column_stack([(i + di) // n, (j + dj) // n, (k + dk) // n]))
        # a line is fixed by the two other coordinates; position along it by its own
        other = [c for c, d in zip((i, j, k), (di, dj, dk)) if d == 0]
        line.append(f * n * n + other[0] * n + other[1])
        pos.append((i, j, k)[f])
        fam.append(np.full(len(s), f))
    return (sites, np.concatenate(a), np.concatenate(b), np.concatenate(sh), np.concatenate(line),
            np.concatenate(pos), np.concatenate(fam), np.eye(3), n)


FCC_DIRS = np.array([[1, 1, 0], [1, -1, 0], [1, 0, 1], [1, 0, -1], [0, 1, 1], [0, 1, -1]])


def _fcc_bonds(n):
    """FCC in half-cell units ``h = a/2``: sites with even ``x + y + z`` in [0, 2n)^3."""
    m = 2 * n
    x, y, z = np.meshgrid(np.arange(m), np.arange(m), np.arange(m), indexing="ij")
    even = ((x + y + z) % 2 == 0).ravel()
    x, y, z = x.ravel()[even], y.ravel()[even], z.ravel()[even]
    lookup = np.full(m ** 3, -1)
    lookup[(x * m + y) * m + z] = np.arange(len(x))
    sites = 0.5 * np.column_stack([x, y, z]).astype(float)
    a, b, sh, line, pos, fam = [], [], [], [], [], []
    for f, d in enumerate(FCC_DIRS):
        X, Y, Z = x + d[0], y + d[1], z + d[2]
        a.append(np.arange(len(x)))
        b.append(lookup[((X % m) * m + Y % m) * m + Z % m])
        sh.append(np.column_stack([X // m, Y // m, Z // m]))
        c = np.column_stack([x, y, z])
        ax = int(np.flatnonzero(d)[0])            # first non-zero component: the position along the line
        bx = int(np.flatnonzero(d)[1])
        free = 3 - ax - bx                          # the coordinate constant along the line
        inv = (c[:, bx] - d[bx] * d[ax] * c[:, ax]) % m
        line.append(f * m * m + inv * m + c[:, free])
        pos.append(c[:, ax])
        fam.append(np.full(len(x), f))
    t = FCC_DIRS / np.sqrt(2.0)
    return (sites, np.concatenate(a), np.concatenate(b), np.concatenate(sh), np.concatenate(line),
            np.concatenate(pos), np.concatenate(fam), t, m)


def line_runs(line, pos, keep, length):
    """(nb,) fibre label of every kept bond: one per run of consecutive kept bonds
    along a line (cyclic: a fully kept line is one closed fibre); -1 for removed bonds.

    ``line`` (nb,) line id, ``pos`` (nb,) position 0..length-1 along it, every
    line having exactly ``length`` bonds.
    """
    _, lid = np.unique(line, return_inverse=True)
    nl = lid.max() + 1
    K = np.zeros((nl, length), bool)
    B = np.full((nl, length), -1)
    K[lid, pos] = keep
    B[lid, pos] = np.arange(len(line))
    start = K & ~np.roll(K, 1, axis=1)
    c = np.cumsum(start, axis=1)
    n_start = c[:, -1]
    off = np.concatenate([[0], np.cumsum(n_start)[:-1]])
    lab = off[:, None] + c - 1
    wrap = (c == 0) & K                                # before the line's first start: its last run
    lab = np.where(wrap & (n_start[:, None] > 0), (off + n_start - 1)[:, None], lab)
    full = n_start == 0                                # a fully kept (or empty) line: one ring
    ring = np.cumsum(full) - 1 + n_start.sum()
    lab = np.where(wrap & full[:, None], ring[:, None], lab)
    out = np.full(len(line), -1)
    out[B[K]] = lab[K]
    return out


#: most bonds a lattice may have: every index (bond, site, dof: 12 per bond at most) an int64
MAX_BONDS = np.iinfo(np.int64).max // 64


def _lattice(kind, n, a, mu, l_b, p, seed, fibres, prune, wrap):
    check_positive(a=a, mu=mu, l_b=l_b)
    try:
        kappa = float(mu) * float(l_b) ** 2
    except OverflowError:
        kappa = math.inf
    if not math.isfinite(kappa):
        raise FemnetError(f"l_b = {l_b:g} gives no finite bending stiffness kappa = mu l_b^2")
    if fibres not in FIBRES:
        raise FemnetError(f"fibres must be one of {FIBRES} (got {fibres!r})")
    if wrap not in WRAP3:
        raise FemnetError(f"wrap must be one of {tuple(WRAP3)} (got {wrap!r})")
    n_min = 3 if kind == "sc" else 2
    if int(n) != n or n < n_min:
        raise FemnetError(f"{kind} lattice needs an integer n >= {n_min} cells per side (got {n})")
    n = int(n)
    if (3 if kind == "sc" else 24) * n ** 3 > MAX_BONDS:
        raise FemnetError(f"a {kind} lattice of n = {n} cells per side has more bonds than int64 "
                          f"indices can number")
    p = float(p)
    if not 0 <= p <= 1:
        raise FemnetError(f"bond occupation p must lie in [0, 1] (got {p})")
    sites, A, B, sh, line, pos, fam, t, length = (_sc_bonds if kind == "sc" else _fcc_bonds)(n)
    box = np.full(3, n * float(a))
    pts = sites * a
    nb = len(A)
    keep = np.ones(nb, bool) if p == 1 else as_generator(seed).random(nb) < p
    if prune:
        ns = len(pts)
        keep = strip_dangling(ns, A, B, keep)
        lab = component_labels(ns, A[keep], B[keep])
        ok, _ = wrapping_clusters(pts, A[keep], B[keep], box, lab.max() + 1, lab, WRAP3[wrap])
        keep[keep] = ok[lab[A[keep]]]
    if not keep.any():
        error = NoSpanningClusterError if prune else FemnetError
        raise error(f"no bond of the diluted {kind} lattice survives (p = {p:g}, n = {n})"
                    + (": no cluster wraps the box" if prune else ""))
    fil = line_runs(line, pos, keep, length) if fibres == "lines" else np.arange(nb)
    used_nodes = np.unique(np.concatenate([A[keep], B[keep]]))
    new = np.full(len(pts), -1)
    new[used_nodes] = np.arange(len(used_nodes))
    seg = np.column_stack([new[A[keep]], new[B[keep]]]).astype(np.int64)
    ufil, f = np.unique(fil[keep], return_inverse=True)
    first = np.zeros(len(ufil), np.int64)
    first[f[::-1]] = np.flatnonzero(keep)[::-1]        # a bond of each fibre: its family
    tan = t[fam[first]]
    l_bond = float(a) * (1.0 if kind == "sc" else np.sqrt(0.5))
    return Network3D(points=pts[used_nodes], segments=seg, filament=f.astype(np.int64),
                     boundary=np.zeros(len(used_nodes), bool), filament_angle=azimuth(tan),
                     L=float(box[0]), mu=float(mu), l_b=float(l_b), kappa=kappa,
                     l_c=l_bond, R=np.nan, seed=seed if isinstance(seed, (int, np.integer)) else -1,
                     shift=sh[keep].astype(np.int64), box=box, filament_tangent=tan,
                     lattice=kind, spacing=float(a))


def simple_cubic(n, a=1.0, mu=1.0, l_b=1.0, p=1.0, seed=None, fibres="lines", prune=True, wrap="all"):
    """Periodic simple-cubic lattice of ``n^3`` sites (box side ``n a``, ``n >= 3``).

    ``p`` bond occupation (``seed`` required when ``p < 1``), ``fibres``
    ``"lines"`` | ``"bonds"``, ``l_b`` bending length (``kappa = mu l_b^2``).
    Returns a :class:`~femnet.network.model3d.Network3D` (module docstring).
    """
    return _lattice("sc", n, a, mu, l_b, p, seed, fibres, prune, wrap)


def fcc(n, a=1.0, mu=1.0, l_b=1.0, p=1.0, seed=None, fibres="lines", prune=True, wrap="all"):
    """Periodic FCC lattice of ``4 n^3`` sites (cubic cell ``a``, box ``n a``, ``n >= 2``),
    nearest-neighbour bonds of length ``a/sqrt(2)``; parameters as :func:`simple_cubic`."""
    return _lattice("fcc", n, a, mu, l_b, p, seed, fibres, prune, wrap)


def simple_cubic_moduli(a, mu, kappa, joint="hinged", k_theta=None):
    r"""Exact 6 x 6 elastic tensor of the undiluted simple-cubic lattice of straight lines.

    Voigt order ``(xx, yy, zz, yz, xz, xy)`` with engineering shears
    (``gamma_yz = 2 eps_yz``), energy per volume ``1/2 e^T C e``; ``mu`` the
    stretching modulus (force), ``kappa`` the bending modulus (force
    length^2) of the fibres, ``a`` the lattice spacing.

    Derivation.  The lattice is Bravais (one site per cell) and the energy is
    a convex quadratic invariant under the lattice translations, so for a
    homogeneous strain a minimiser exists with the same fluctuation at every
    site: the sites move affinely (up to a rigid translation) and every line
    of one family turns by one rotation vector.  A bond along x of length a
    then stretches by ``a eps_xx``, energy ``mu a eps_xx^2 / 2``; per volume
    ``a^3`` with three bonds: ``C11 = C22 = C33 = mu / a^2``, ``C12 = 0``
    (no bond couples two axes).  Under the shear ``gamma = 2 eps_xy`` an
    x-bond's chord turns by ``+gamma/2`` about z, a y-bond's by ``-gamma/2``;
    an Euler-Bernoulli bond with both end rotations ``theta`` and chord
    rotation ``psi`` stores ``6 kappa (theta - psi)^2 / a``; z-lines are
    untouched (uniform rotation: no twist).

    * ``hinged`` (ball joints, each line its own rotation): each line turns
      with its chord, ``theta = psi``: zero energy, ``C44 = C55 = C66 = 0``
      (affine shear maps straight lines to straight lines of unchanged length:
      the lattice is floppy in shear).
    * ``welded`` (one rotation per site): ``theta`` common to x and y lines,
      ``theta = 0`` by symmetry, energy ``2 x 6 kappa (gamma/2)^2 / a`` per
      cell: ``C44 = 6 kappa / a^4``.
    * ``spring`` (``1/2 k_theta |theta_i - theta_j|^2`` for each of the three
      pairs of lines at a site): ``theta_y = -theta_x``, ``theta_z = 0``,
      minimising ``12 kappa (theta_x - gamma/2)^2 / a + 3 k_theta theta_x^2``
      gives ``C44 = 6 kappa k_theta / (a^3 (a k_theta + 4 kappa))``
      (-> welded for ``k_theta -> inf``, -> hinged for ``k_theta -> 0``).

    Torsion never enters (no line twists).  The same steps give the square
    lattice in 2D (``C11 = mu/a``, ``C66 = 6 kappa/a^3`` welded,
    ``6 kappa k_theta / (a^2 (a k_theta + 6 kappa))`` spring), which
    ``tests/test_network3d.py`` checks against femnet's 2D bulk solver.
    """
    check_positive(a=a, mu=mu, kappa=kappa)
    if joint not in JOINTS:
        raise FemnetError(f"joint must be one of {JOINTS} (got {joint!r})")
    C = np.zeros((6, 6))
    C[[0, 1, 2], [0, 1, 2]] = mu / a ** 2
    if joint == "welded":
        g = 6.0 * kappa / a ** 4
    elif joint == "spring":
        if k_theta is None or not np.isfinite(k_theta) or k_theta < 0:
            raise FemnetError(f"spring joints need k_theta >= 0 (got {k_theta})")
        g = 6.0 * kappa * k_theta / (a ** 3 * (a * k_theta + 4.0 * kappa))
    else:
        g = 0.0
    C[[3, 4, 5], [3, 4, 5]] = g
    return C


def fcc_moduli(a, mu):
    r"""Exact 6 x 6 elastic tensor of the undiluted FCC lattice with hinged joints.

    Holds for ``fibres="lines"`` (any ``kappa``) and ``fibres="bonds"``.  The
    argument of :func:`simple_cubic_moduli` (a Bravais lattice: sites move
    affinely, each line turns with its chord) makes every line stay straight
    at zero bending energy, so the tensor is the affine stretching one,
    :math:`C_{ijkl} = \frac{\mu}{a^3}\sum_{\rm cell} l\,t_it_jt_kt_l` over the
    24 bonds (length ``a/sqrt2``) of a cubic cell: ``sum t_x^4 = 4``,
    ``sum t_x^2 t_y^2 = 2``, hence

    ``C11 = 2 sqrt2 mu / a^2``, ``C12 = C44 = sqrt2 mu / a^2``

    (cubic, Cauchy ``C12 = C44``; bulk modulus ``(C11 + 2 C12)/3 = 4 sqrt2 mu / (3 a^2)``).
    Welded or spring joints add bending (the six line families want
    different rotations at a site); no closed form is given for them.
    """
    check_positive(a=a, mu=mu)
    c = np.sqrt(2.0) * mu / a ** 2
    C = np.zeros((6, 6))
    C[:3, :3] = c
    C[[0, 1, 2], [0, 1, 2]] = 2 * c
    C[[3, 4, 5], [3, 4, 5]] = c
    return C


class Welded:
    """A view of a network with every crosslink welded (crosslink code 1 of
    :data:`femnet.frame.dofs.JOINT_KINDS`; the generated networks' own joints are
    hinged): the hinged simple-cubic lattice is a mechanism in shear, the welded
    one is rigid (:func:`simple_cubic_moduli`).  Every other attribute is the
    network's."""

    def __init__(self, net):
        self.net = net

    def __getattr__(self, name):
        return getattr(self.net, name)

    @property
    def joint(self):
        return np.ones(self.net.n_nodes, np.int8)
