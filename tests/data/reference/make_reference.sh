#!/bin/sh
# Reference outputs of femnet 0.2.0 (main at 217882f, before the issue-20 redesign).
# tests/test_reference.py re-runs these commands and compares every number to 1e-12.
# Regenerate only on purpose (a deliberate change of results), from this folder:
#   sh make_reference.sh
set -e
femnet network --L-over-lc 12 --lambda-over-L 0.191 --R 0.8 --seed 3 -o net.npz
femnet solve net.npz -o net_monopole.npz --angle 30
femnet solve net.npz -o net_dipole.npz --load dipole
femnet solve net.npz -o net_midpoints.npz --midpoints
femnet problem --network net.npz --force 0.3 -0.2 -o net_problem.json
femnet solve net_problem.json -o prob_network.npz
femnet problem --fibres fibres.csv --box 2.5 2.5 --crosslinks spring --k-theta 0.05 -o periodic.json
python -c "import json; p = json.load(open('periodic.json')); p['strain'] = [[0.01, 0.004], [0.004, -0.002]]; p['loads'] = [{'node': 3, 'force': [0.01, 0.02]}]; json.dump(p, open('periodic.json', 'w'))"
femnet solve periodic.json -o prob_periodic.npz
femnet problem --fibres fibres.csv --crosslinks welded -o welded.json
python -c "import json; p = json.load(open('welded.json')); p['supports'] = [{'node': 0, 'fix': ['x', 'y', 'theta']}, {'node': 7, 'fix': ['x', 'y']}, {'node': 20, 'displacement': [0.002, -0.001]}]; p['loads'] = [{'node': 11, 'force': [0.0, 0.001]}]; json.dump(p, open('welded.json', 'w'))"
femnet solve welded.json -o prob_welded.npz
femnet solve cantilever.json -o prob_cantilever.npz
femnet solve cantilever.json --nonlinear --steps 4 -o prob_cantilever_nl.npz
femnet bulk --L-over-lc 12 --lambda-over-L 0.191 --box 2.5 -n 2 --seed 4 --csv > bulk.csv
femnet shear --L-over-lc 10 --lambda-over-L 0.191 --box 2.2 -n 1 --seed 2 --strain-max 0.05 --steps 4 --csv > shear.csv
femnet greens --L-over-lc 12 --lambda-over-L 0.191 --box 2.5 -n 2 --sources 3 --seed 5 --radial-bins 5 --angular-bins 8 --cart-bins 4 --batches 2 --workers 1 -q -o greens.h5
femnet ensemble --L-over-lc 12 --lambda-over-L 0.191 -n 2 --seed 6 --radial-bins 5 --angular-bins 8 --cart-bins 4 --batches 2 --workers 1 -q -o ensemble.h5
