"""Products ``K X`` of the element-form stiffness with many columns.

:class:`~femnet.frame.assembly.ElementSystem` sums element vectors with one
``bincount`` over ``n_dof x k`` bins, which for ``k`` ~ 100 columns costs
more than the triangular solves.  :class:`ManyColumnSystem` does the same
element products and sums them with a sparse 0/1 scatter matrix built once;
each row's terms are added in element order, as ``bincount`` adds them, so the
result is bit-identical (tested) at a tenth of the cost.
"""

from functools import cached_property

import numpy as np
import scipy.sparse as sp


class ManyColumnSystem:
    """An :class:`~femnet.frame.assembly.ElementSystem` with a fast multi-column ``@``.

    Everything else (``diagonal``, ``triplets``, ``matvec_extended``, ``blocks``,
    ``gather``, ``F``, ``k``, ``edofs``, ...) is the wrapped system's.
    """

    def __init__(self, system):
        self.system = system

    def __getattr__(self, name):
        return getattr(self.system, name)

    @cached_property
    def _scatter(self):
        e = self.system.edofs.ravel()
        ok = np.nonzero(e >= 0)[0]
        return sp.csr_matrix((np.ones(len(ok)), (e[ok], ok)), shape=(self.system.n_dof, e.size))

    def __matmul__(self, X):
        s = self.system
        X = np.asarray(X, dtype=float)
        X2 = X.reshape(s.n_dof, -1)
        proj = np.matmul(s.F, s.gather(X2)) * s.k[:, :, None]                 # (e, 3, k)
        v = np.matmul(s.F.transpose(0, 2, 1), proj)                             # (e, 6, k)
        out = self._scatter @ v.reshape(-1, v.shape[2])
        return out[:, 0] if X.ndim == 1 else out
