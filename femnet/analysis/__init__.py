"""Analysis of displacement fields and profiles: angular mode decomposition (Head,
Levine & MacKintosh 2005, :mod:`~femnet.analysis.modes`), affine moduli
(:mod:`~femnet.analysis.affine`), decay-form fits with jackknife errors
(:mod:`~femnet.analysis.fits`)."""
