"""Vectorised global assembly of the frame stiffness matrix.

The stiffness is kept as element blocks (:class:`ElementSystem`) from which
everything a solve needs is computed without a Python loop: the diagonal
(``bincount``), products ``K x`` (gather, batched w x w product, scatter), and
COO triplets for a sparse factorization (one build, optionally only the lower
triangle).  A scipy CSR matrix is built only when a consumer asks for one.

The same code serves both dimensions: an element has ``w`` dofs and ``R``
rank-one terms, ``w = 6``, ``R = 3`` in 2D and ``w = 12``, ``R = 6`` in 3D
(:mod:`femnet.frame.elements`); every shape below is read off the factors.
"""

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from femnet.frame.dofs import dof_nodes
from femnet.frame.elements import N_TERMS, element_factors, factors_to_blocks, rotation


#: elements per chunk of the lower-triangle build
_CHUNK = 1 << 15
#: elements per chunk of products ``K X`` (at least): temporaries of (chunk, 6, k)
#: stay small (5 MB at k = 96), in cache and reused by malloc, not mapped afresh
_PRODUCT_CHUNK = 1 << 10
#: at most this many chunks: building each chunk's scatter matrix has a fixed cost
#: (97 chunks of 1024 took 0.065 s at R = 5 L, a twentieth of a whole solve)
_PRODUCT_CHUNKS = 32


def scatter(edofs, values, n_dof):
    """Sum element vectors into global ones: the transpose of a gather.

    ``values`` (e, w) or (e, w, k) at ``edofs`` (e, w) (-1: fixed, dropped);
    returns (n_dof,) or (n_dof, k), of the dtype of ``values`` (double via
    ``bincount``; ``np.add.at`` for extended precision, which bincount lacks).
    """
    vec = values.ndim == 2
    v = values.reshape(values.shape[0], values.shape[1], -1)
    k = v.shape[2]
    ok = edofs >= 0
    if v.dtype == np.longdouble:
        out = np.zeros((n_dof, k), dtype=v.dtype)
        np.add.at(out, edofs[ok], v[ok])
    else:
        idx = (edofs[ok][:, None] * k + np.arange(k)).ravel()
        out = np.bincount(idx, v[ok].ravel(), minlength=n_dof * k).reshape(n_dof, k)
    return out[:, 0] if vec else out


def _add_rows(out, rows, Z):
    """``out[rows] += Z`` (``rows`` distinct; ``out`` C-contiguous), the same
    sums, faster: rows moved as single items."""
    item = out.view(np.dtype((np.void, out.itemsize * out.shape[1]))).ravel()
    acc = np.take(out, rows, axis=0)
    acc += Z
    item[rows] = acc.view(item.dtype).ravel()


@dataclass
class ElementSystem:
    """``K = sum_e P_e^T K_e P_e`` in element form, ``K_e = sum_r k_r F_r F_r^T``.

    ``F`` (e, R, w) and ``k`` (e, R) the rank-one factors (terms as in
    :data:`~femnet.frame.elements.TERMS`: 2D ``R = 3``, ``w = 6``; 3D ``R = 6``,
    ``w = 12``), ``t`` (e, dim) unit tangents, ``lengths`` (e,), ``edofs``
    (e, w) global dofs (-1: fixed), ``n_dof``.  ``coords`` (n_dof, dim), optional, is the
    position of the node each dof belongs to (translations and rotations
    alike); the solvers' fill-reducing ordering reads it
    (:mod:`femnet.solvers.ordering`); None: unknown.
    """

    F: np.ndarray
    k: np.ndarray
    t: np.ndarray
    lengths: np.ndarray
    edofs: np.ndarray
    n_dof: int
    coords: np.ndarray | None = field(default=None, kw_only=True)

    @property
    def shape(self):
        return (self.n_dof, self.n_dof)

    @cached_property
    def Ke(self):
        """(e, w, w) element blocks in global axes."""
        return factors_to_blocks(self.F, self.k)

    def blocks(self, idx):
        """(len(idx), w, w) element blocks of the elements ``idx`` only."""
        return factors_to_blocks(self.F[idx], self.k[idx])

    @property
    def T(self):
        """(e, w, w) rotations from global to local axes
        (:func:`~femnet.frame.elements.rotation`)."""
        return rotation(self.t)

    @cached_property
    def padded_dofs(self):
        """``edofs`` with fixed dofs pointing at an extra zero row ``n_dof``."""
        return np.where(self.edofs >= 0, self.edofs, self.n_dof)

    def padded(self, X):
        """(n_dof + 1, k) ``X`` with the zero row that :attr:`padded_dofs` points
        fixed dofs at: ``padded(X)[padded_dofs[idx]]`` are the element values of
        the elements ``idx``."""
        return np.vstack([X, np.zeros((1, X.shape[1]), dtype=X.dtype)])

    def gather(self, X):
        """(e, w, k) element values of the (n_dof, k) array ``X`` (fixed dofs 0)."""
        return self.padded(X)[self.padded_dofs]

    def diagonal(self):
        d = np.einsum("er,eri->ei", self.k, self.F ** 2)
        ok = self.edofs >= 0
        return np.bincount(self.edofs[ok], d[ok], minlength=self.n_dof)

    @cached_property
    def _product_chunk(self):
        """Elements per product chunk: :data:`_PRODUCT_CHUNK`, or more so that
        there are at most :data:`_PRODUCT_CHUNKS`."""
        return max(_PRODUCT_CHUNK, -(-len(self.edofs) // _PRODUCT_CHUNKS))

    @cached_property
    def _scatter_chunks(self):
        """Per chunk of :attr:`_product_chunk` elements, ``(dofs, S)``: the
        free dofs it touches and the (len(dofs), w chunk) 0/1 CSR matrix that
        sums its element vectors onto them (each row's slots in element
        order).  Built from one stable sort of all slots by (chunk, dof), the
        compressed rows written directly (no COO conversion per chunk)."""
        out, ch = [], self._product_chunk
        e_all = self.edofs.ravel()
        w = self.edofs.shape[1]
        slot = np.nonzero(e_all >= 0)[0]                    # free slots, in element order
        dof = e_all[slot]
        key = (slot // (w * ch)) * np.int64(self.n_dof + 1) + dof
        # by chunk, dof; slot order kept (16-bit keys where they fit: a radix sort)
        order = np.argsort(key.astype(np.uint16) if len(key) and key.max() < 2 ** 16 else key,
                           kind="stable")
        key, slot = key[order], slot[order]
        new = np.empty(len(key), bool)                       # first slot of each (chunk, dof)
        new[:1] = True
        np.not_equal(key[1:], key[:-1], out=new[1:])
        starts = np.nonzero(new)[0]
        chunk_of = key[starts] // (self.n_dof + 1)
        bounds = np.searchsorted(chunk_of, np.arange(-(-len(self.edofs) // ch) + 1))
        # one array of ones: every chunk's data is a view
        ones = np.ones(w * min(ch, len(self.edofs)))
        for c in range(len(bounds) - 1):
            r0, r1 = bounds[c], bounds[c + 1]
            lo = starts[r0] if r0 < len(starts) else len(key)
            hi = starts[r1] if r1 < len(starts) else len(key)
            size = w * min(ch, len(self.edofs) - c * ch)
            indptr = np.append(starts[r0:r1], hi) - lo
            S = sp.csr_matrix((ones[:hi - lo], (slot[lo:hi] - c * ch * w).astype(np.int32),
                               indptr.astype(np.int32)), shape=(r1 - r0, size))
            S.has_sorted_indices = True
            out.append((key[starts[r0:r1]] % (self.n_dof + 1), S))
        return out

    def prepare_product(self):
        """Build what :meth:`__matmul__` caches (the chunks' scatter matrices)
        now, e.g. while another thread works (the solver, during METIS)."""
        self._scatter_chunks

    def __matmul__(self, X):
        return self.product(X)

    def product(self, X, visit=None):
        """``K X`` for ``X`` (n_dof,) or (n_dof, k); ``visit(elements, p)``, if
        given, is called for every chunk with its slice of elements and their
        projections ``p = F x_e`` (c, R, k) (before the stiffness ``k``: what
        the energies ``1/2 k p^2`` need, :meth:`~femnet.frame.factorized.Factorization.solve_energies`).

        Element chunk by element chunk, so the temporaries are chunk-sized
        whatever the network; each chunk's element vectors are summed onto the
        dofs it touches by a sparse 0/1 matrix (in element order).  The
        element form is kept, not an assembled matrix: ``F^T k (F x)`` takes
        the difference of nearby displacements before the large stiffness of
        a short segment multiplies it, so residuals keep the accuracy that
        refinement needs (an assembled CSR residual stalled above 1e-10 at
        W = 4 L and fell back to extended precision)."""
        X = np.asarray(X, dtype=float)
        vec = X.ndim == 1
        # rows gathered whole: one C-order copy of the solver's Fortran columns (a gather of
        # strided rows, or of one column after another, was 1-4x slower: 96 columns 0.15 s
        # against 0.04 s at W = 4 L; no slower for one)
        X2 = np.ascontiguousarray(X.reshape(self.n_dof, -1))
        out = np.zeros_like(X2)
        for c, (dofs, S) in enumerate(self._scatter_chunks):
            sl = slice(c * self._product_chunk, (c + 1) * self._product_chunk)
            F, e = self.F[sl], self.edofs[sl]
            Xe = np.take(X2, np.maximum(e, 0), axis=0)     # chunk-sized: no padded copy of X
            Xe[e < 0] = 0.0
            proj = np.matmul(F, Xe)                                                  # (e, R, k)
            if visit is not None:
                visit(sl, proj)
            proj *= self.k[sl, :, None]
            _add_rows(out, dofs, S @ np.matmul(F.transpose(0, 2, 1), proj).reshape(-1, X2.shape[1]))
        return out[:, 0] if vec else out

    def matvec_extended(self, X):
        """``K X`` in extended precision (``np.longdouble``), for residuals of
        ill-conditioned systems (mixed-precision iterative refinement)."""
        X2 = np.asarray(X).reshape(self.n_dof, -1).astype(np.longdouble)
        F = self.F.astype(np.longdouble)
        proj = np.matmul(F, self.gather(X2)) * self.k.astype(np.longdouble)[:, :, None]
        return scatter(self.edofs, np.matmul(F.transpose(0, 2, 1), proj), self.n_dof)

    def triplets(self, lower=False, scale=None, out=None, numbering=None):
        """``(rows, cols, vals)`` of all element contributions (duplicates not summed).

        ``lower=True`` gives the lower triangle only, from the ``w (w + 1) / 2``
        distinct entries of each symmetric block; ``scale`` (n_dof,), with ``lower``,
        gives the entries of ``D K D``, ``D = diag(scale)``, folded into the
        factors (no gather of the scale per entry); ``out``, with ``lower``:
        three arrays (int64, int64, float) of :meth:`n_lower_triplets` to
        write them into (e.g. views of a solver's own buffers); ``numbering``
        (n_dof,), with ``lower``: the entries of ``P K P^T`` with dof ``i``
        renumbered ``numbering[i]`` (rows >= cols in the new numbers; ``scale``
        stays indexed by the old ones), i.e. the lower triangle of ``K(p, p)``
        for the permutation ``p`` whose inverse is ``numbering``.
        """
        if lower:
            return self._lower_triplets(scale, out, numbering)
        if numbering is not None:
            raise ValueError("numbering needs lower=True")
        e, w = self.edofs.shape
        rows = np.broadcast_to(self.edofs[:, :, None], (e, w, w))
        cols = np.broadcast_to(self.edofs[:, None, :], (e, w, w))
        ok = (rows >= 0) & (cols >= 0)
        return rows[ok], cols[ok], self.Ke[ok]

    def n_lower_triplets(self):
        """Number of lower-triangle triplets: pairs ``p <= q`` of free slots per element."""
        return self._n_lower

    @cached_property
    def _n_lower(self):
        nfree = np.count_nonzero(self.edofs >= 0, axis=1)
        return int(np.sum(nfree * (nfree + 1) // 2))

    def _lower_triplets(self, scale, out=None, numbering=None):
        """Lower-triangle triplets, built in chunks of elements into arrays of
        the final size (the temporaries stay chunk-sized)."""
        p, q = np.triu_indices(self.edofs.shape[1])
        n = self.n_lower_triplets()
        rows, cols, vals = out if out is not None else (np.empty(n, np.int64), np.empty(n, np.int64),
                                                        np.empty(n))
        pad = None if scale is None else np.append(scale, 0.0)
        renumber = None if numbering is None else np.append(numbering, -1)
        itype = np.int32 if self.n_dof < 2 ** 31 - 1 else np.int64      # half the index traffic
        pos = 0
        for s in range(0, len(self.edofs), _CHUNK):   # chunks bound memory; each is vectorised
            sl = slice(s, s + _CHUNK)
            v = self._upper_entries(sl, pad, p, q)
            e = self.edofs[sl] if renumber is None else renumber[self.edofs[sl]]   # -1 stays -1
            e = e.astype(itype, copy=False)
            a, b = e[:, p], e[:, q]
            c = np.minimum(a, b)
            idx = np.flatnonzero(c >= 0)               # one index for the three selections
            m = len(idx)
            rows[pos:pos + m] = np.take(np.maximum(a, b), idx)
            cols[pos:pos + m], vals[pos:pos + m] = np.take(c, idx), np.take(v, idx)
            pos += m
        return rows, cols, vals

    def _upper_entries(self, sl, pad, p, q):
        """(len, len(p)) entries ``(p, q)`` of the blocks of the elements ``sl``, those of
        ``D K_e D`` where ``pad`` (``scale`` with a trailing 0 for the fixed dofs) is given."""
        F = self.F[sl]
        if pad is not None:                            # fixed dofs (-1) read pad's last entry, 0
            F = F * pad[self.edofs[sl]][:, None, :]
        return np.matmul((F * self.k[sl, :, None]).transpose(0, 2, 1), F)[:, p, q]

    def upper_entries(self):
        """(e, w (w + 1) / 2) distinct entries of every element block ``K_e``, the pairs
        ``p <= q`` of ``np.triu_indices(w)``, fixed dofs included: the values of
        :meth:`triplets` (``lower=True``, unscaled) before the fixed dofs are dropped, for
        a caller that keeps its own layout of them (one array, no chunks)."""
        p, q = np.triu_indices(self.edofs.shape[1])
        return self._upper_entries(slice(None), None, p, q)

    def csr(self):
        r, c, v = self.triplets()
        return sp.csr_matrix((v, (r, c)), shape=self.shape)


def spring_elements(dofs):
    """Rotational springs ``1/2 k (theta_i - theta_j)^2`` as rank-one elements.

    Each spring (one rotation component of one pair in 3D) is an element of
    the segments' shape whose only dofs are the first rotation slot of each
    end (``F_0 = e_a - e_b``, ``k_0 = k_theta``; the other terms zero), so
    products, diagonal, triplets and energies treat it like a segment.
    Returns ``(F, k, t, lengths, edofs)``.
    """
    s, dim, w = dofs.n_springs, dofs.dim, dofs.end_width
    R = N_TERMS[dim]
    ra, rb = dofs.rotation_columns(0)[0], dofs.rotation_columns(1)[0]
    F = np.zeros((s, R, 2 * w))
    F[:, 0, ra], F[:, 0, rb] = 1.0, -1.0
    k = np.zeros((s, R))
    k[:, 0] = dofs.spring_k if s else 0.0
    edofs = np.full((s, 2 * w), -1, dtype=np.int64)
    if s:
        edofs[:, ra], edofs[:, rb] = dofs.springs[:, 0], dofs.springs[:, 1]
    return F, k, np.tile(np.eye(dim)[0], (s, 1)), np.ones(s), edofs


def element_system(net, dofs):
    """Element blocks of ``net`` numbered by ``dofs`` (2D or 3D, from
    ``dofs.dim``); with explicit midpoints each segment is two elements of
    half length (first halves, then second).  Rotational springs
    (``dofs.springs``) follow the segment elements.  ``net.mu``,
    ``net.kappa`` and, in 3D, the optional ``net.kappa_t`` may be scalars or
    per-segment (m,) arrays.  ``coords`` is filled from ``net.points`` (see
    :func:`dof_coords`)."""
    v = net.segment_vectors()
    coords = dof_coords(net, dofs)
    kt = getattr(net, "kappa_t", None) if dofs.dim == 3 else None
    if dofs.mid is None:
        parts = [(*element_factors(v, net.kappa, net.mu, kt), dofs.elem)]
    else:
        F, k, t, l = element_factors(0.5 * v, net.kappa, net.mu, kt)
        w = dofs.end_width
        first = np.column_stack([dofs.elem[:, :w], dofs.mid])
        second = np.column_stack([dofs.mid, dofs.elem[:, w:]])
        parts = [(F, k, t, l, first), (F, k, t, l, second)]
    if dofs.n_springs:
        parts.append(spring_elements(dofs))
    if len(parts) == 1:
        return ElementSystem(*parts[0], dofs.n_dof, coords=coords)
    return ElementSystem(*(np.concatenate(a) for a in zip(*parts)), dofs.n_dof, coords=coords)


def dof_coords(net, dofs):
    """(n_dof, dim) position of the node each dof belongs to
    (:func:`~femnet.frame.dofs.dof_nodes`); midpoint dofs at the segment
    midpoint."""
    xy = net.points[dof_nodes(net, dofs)]
    if dofs.mid is not None:
        xy[dofs.mid] = net.points[net.segments].mean(axis=1)[:, None, :]
    return xy


def assemble(net, dofs):
    """Global stiffness ``K`` (n_dof, n_dof) CSR, symmetric positive semi-definite."""
    return element_system(net, dofs).csr()
