"""Every file format, each writer atomic (:mod:`~femnet.io.atomic`).

``npz`` networks and solutions (:mod:`~femnet.io.npz`), problem JSON
(:mod:`~femnet.io.problemfile`), VTU (:mod:`~femnet.io.vtu`), fibre tables and
CT-FIRE results (:mod:`~femnet.io.fibres`), the shear npz
(:mod:`~femnet.io.shear`), CSV tables (:mod:`~femnet.io.table`), the HDF5
results files' atomic writes and checksums (:mod:`~femnet.io.hdf5`; each study
declares its layout), and the bounded reading of user files
(:mod:`~femnet.io.inputs`).
"""
