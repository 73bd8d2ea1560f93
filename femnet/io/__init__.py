"""Files: ``.npz`` (networks, solutions, problem solutions; :mod:`~femnet.io.npz`),
VTU (:mod:`~femnet.io.vtu`), atomic writes for every writer
(:mod:`~femnet.io.atomic`) and the reading of user files (:mod:`~femnet.io.inputs`).

The HDF5 results files live with the runs that write them: the ensembles'
:mod:`femnet.ensemble.store`, the shear runs' :mod:`femnet.nonlinear.shear_store`;
problem files (JSON) with the problems, :mod:`femnet.problem.jsonio`.
"""
