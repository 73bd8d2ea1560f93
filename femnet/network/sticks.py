"""Random deposition of straight sticks and the search for their crossings.

Array layouts (used throughout :mod:`femnet.network`):

``centres``  (N, 2) float, stick midpoints
``angles``   (N,) float, orientation in [0, 2 pi): tangent ``t = (cos, sin)``
a point on stick ``i`` is ``centres[i] + s * t_i`` with ``s`` in [-L/2, L/2].

Crossings are found among candidate pairs whose centres lie closer than ``L``
(a k-d tree query, O(N log N)), so a disc of radius 10 L is practical.
"""

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree


@dataclass(frozen=True)
class Sticks:
    """Deposited sticks of common length ``L``; ``box`` is set for periodic ones."""

    centres: np.ndarray
    angles: np.ndarray
    L: float
    box: np.ndarray | None = None

    @property
    def tangents(self):
        return np.column_stack([np.cos(self.angles), np.sin(self.angles)])

    def __len__(self):
        return len(self.angles)


@dataclass(frozen=True)
class Crossings:
    """Pairwise stick crossings.

    ``pairs`` (k, 2) int stick indices, ``s`` (k, 2) arc-length coordinates of the
    crossing on each stick, ``xy`` (k, 2) crossing position (wrapped into the
    box for periodic sticks).
    """

    pairs: np.ndarray
    s: np.ndarray
    xy: np.ndarray


def deposit_disc(n, radius, L, rng):
    """``n`` sticks with centres uniform in a disc of ``radius`` about 0."""
    r = radius * np.sqrt(rng.random(n))
    phi = 2 * np.pi * rng.random(n)
    centres = np.column_stack([r * np.cos(phi), r * np.sin(phi)])
    return Sticks(centres, 2 * np.pi * rng.random(n), float(L))


def deposit_box(n, box, L, rng):
    """``n`` sticks with centres uniform in the periodic box ``box = (Lx, Ly)``."""
    box = np.asarray(box, dtype=float)
    return Sticks(rng.random((n, 2)) * box, 2 * np.pi * rng.random(n), float(L), box)


def _cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def find_crossings(sticks):
    """All crossings between sticks (minimum-image convention if periodic)."""
    L = sticks.L
    if sticks.box is not None and np.any(sticks.box <= 2 * L):
        raise ValueError("periodic box must be wider than 2 L so that two sticks cross at most once")
    return segment_crossings(sticks.centres, sticks.tangents, np.full(len(sticks), 0.5 * L),
                             sticks.box)


def candidate_pairs(centres, half, box=None, reach=0.0):
    """(p, 2) pairs of pieces whose centres are closer than ``2 max(half) (1 + reach)``:
    every pair that can cross (k-d tree, minimum image with ``box``)."""
    if len(centres) < 2:
        return np.zeros((0, 2), int)
    r = 2.0 * float(np.max(half, initial=0.0)) * (1.0 + reach)
    return cKDTree(centres, boxsize=box).query_pairs(r, output_type="ndarray")


def segment_crossings(centres, tangents, half, box=None, exclude=None, reach=0.0, pairs=None):
    """Crossings of straight pieces ``centres[i] + s t_i``, ``|s| <= half[i]``.

    Candidate pairs come from a k-d tree over the centres with radius
    ``2 max(half)`` (O(N log N) for pieces of bounded length ratio), then an
    exact intersection test; minimum image if ``box`` is given (pieces shorter
    than half the box).  ``exclude`` (N,) labels: pairs with equal labels are
    skipped (pieces of one fibre).  ``reach`` > 0 lets each piece reach
    ``half (1 + reach)``, so that an end lying on another piece up to rounding
    counts as a crossing (traced fibres ending on another).  ``pairs``: the
    :func:`candidate_pairs`, when the caller has them already.  Returns
    :class:`Crossings` with ``s`` the arc coordinates on each piece.
    """
    if pairs is None:
        pairs = candidate_pairs(centres, half, box, reach)
    if exclude is not None and len(pairs):
        pairs = pairs[exclude[pairs[:, 0]] != exclude[pairs[:, 1]]]
    if len(pairs) == 0:
        return Crossings(np.zeros((0, 2), int), np.zeros((0, 2)), np.zeros((0, 2)))
    # component by component on contiguous 1-D arrays: gathers from (N, 2)
    # rows through strided pair columns cost ~3x more (the same arithmetic)
    i, j = np.ascontiguousarray(pairs[:, 0]), np.ascontiguousarray(pairs[:, 1])
    cx, cy = np.ascontiguousarray(centres[:, 0]), np.ascontiguousarray(centres[:, 1])
    tx, ty = np.ascontiguousarray(tangents[:, 0]), np.ascontiguousarray(tangents[:, 1])
    dx, dy = cx[j] - cx[i], cy[j] - cy[i]
    if box is not None:
        dx -= box[0] * np.round(dx / box[0])
        dy -= box[1] * np.round(dy / box[1])
    txi, tyi, txj, tyj = tx[i], ty[i], tx[j], ty[j]
    den = txi * tyj - tyi * txj
    with np.errstate(divide="ignore", invalid="ignore"):
        si = (dx * tyj - dy * txj) / den
        sj = (dx * tyi - dy * txi) / den
    hit = ((np.abs(si) <= half[i] * (1.0 + reach)) & (np.abs(sj) <= half[j] * (1.0 + reach))
           & (den != 0))
    k = np.flatnonzero(hit)                       # one index for the six selections
    i, j, si, sj, txi, tyi = (np.take(a, k) for a in (i, j, si, sj, txi, tyi))
    xy = np.column_stack([cx[i] + si * txi, cy[i] + si * tyi])
    if box is not None:
        xy %= box
    return Crossings(np.column_stack([i, j]), np.column_stack([si, sj]), xy)


def measure_lc(sticks, crossings, select):
    """Measured ``l_c``: mean crosslink-to-crosslink segment length.

    Only sticks with ``select[i]`` true are counted (those whose crossings are
    all present, away from the edge of the deposition region).  Dangling ends
    are excluded by construction.
    """
    f = crossings.pairs.ravel()
    s = crossings.s.ravel()
    keep = select[f]
    f, s = f[keep], s[keep]
    order = np.lexsort((s, f))
    f, s = f[order], s[order]
    same = f[1:] == f[:-1]
    gaps = (s[1:] - s[:-1])[same]
    if len(gaps) == 0:
        return np.nan
    return float(gaps.mean())
