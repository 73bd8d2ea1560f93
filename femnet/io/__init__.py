"""Files written by femnet: ``.npz`` (networks, solutions), HDF5 (ensembles), VTU."""
