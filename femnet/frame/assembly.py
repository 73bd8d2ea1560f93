"""Vectorised global assembly of the frame stiffness matrix (one COO build)."""

import numpy as np
import scipy.sparse as sp

from femnet.frame.elements import global_stiffness


def _scatter(dofs, blocks, n):
    """Sum (e, q, q) element blocks into an (n, n) CSR matrix at ``dofs`` (e, q)."""
    q = dofs.shape[1]
    rows = np.broadcast_to(dofs[:, :, None], (len(dofs), q, q)).ravel()
    cols = np.broadcast_to(dofs[:, None, :], (len(dofs), q, q)).ravel()
    vals = blocks.ravel()
    ok = (rows >= 0) & (cols >= 0)
    return sp.csr_matrix((vals[ok], (rows[ok], cols[ok])), shape=(n, n))


def element_matrices(net, dofs):
    """Element stiffness in global axes and the dofs they act on.

    Returns ``(K (e, 6, 6), T (e, 6, 6), lengths (e,), elem_dofs (e, 6))``; with
    explicit midpoints each segment is two elements of half length.
    """
    v = net.segment_vectors()
    if dofs.mid is None:
        K, T, l = global_stiffness(v, net.kappa, net.mu)
        return K, T, l, dofs.elem
    K, T, l = global_stiffness(0.5 * v, net.kappa, net.mu)
    first = np.column_stack([dofs.elem[:, :3], dofs.mid])
    second = np.column_stack([dofs.mid, dofs.elem[:, 3:]])
    return (np.concatenate([K, K]), np.concatenate([T, T]), np.concatenate([l, l]),
            np.concatenate([first, second]))


def assemble(net, dofs):
    """Global stiffness ``K`` (n_dof, n_dof) CSR, symmetric positive semi-definite."""
    K_e, _, _, edofs = element_matrices(net, dofs)
    return _scatter(edofs, K_e, dofs.n_dof)
