#!/bin/sh
# Golden outputs of the commands tests/data/reference does not cover, written by the code
# before issue 31 (branch i30 at 52fb577; active*.csv|h5 at a971140, their format 2 of issue 33)
# on the machine that runs the tests (AMD EPYC).
# tests/test_golden.py re-runs these commands and compares every number to 1e-12.
# Regenerate only on purpose (a deliberate change of results), from this folder:
#   sh make_golden.sh
set -e
# 2D: VTU, a contracted problem, a problem far from unit scales, 2D networks solved by amg
femnet network --L-over-lc 12 --lambda-over-L 0.191 --R 0.8 --seed 3 -o net.npz
femnet solve net.npz -o net_vtu.npz --vtu net.vtu --load dipole
femnet solve net.npz -o net_amg.npz --solver amg
femnet problem --fibres fibres.csv --box 2.5 2.5 --crosslinks spring --k-theta 0.05 -o periodic.json
python -c "import json; p = json.load(open('periodic.json')); p['strain'] = [[0.01, 0.004], [0.004, -0.002]]; json.dump(p, open('periodic.json', 'w'))"
femnet solve periodic.json --min-segment 0.05 -o prob_contracted.npz
python -c "import json; p = json.load(open('cantilever.json')); s = 2.0 ** -200; p['nodes'] = [[x * s, y * s] for x, y in p['nodes']]; p['fibres'] = [dict(f, kappa=f['kappa'] * s * s) for f in p['fibres']]; p['supports'][1]['displacement'] = [1e-3 * s, 0.0]; p['loads'][0]['force'] = [0.0, -1e-3]; p['loads'][1]['moment'] = 5e-4 * s; json.dump(p, open('tiny.json', 'w'))"
femnet solve tiny.json -o prob_tiny.npz
# 3D: a problem from a fibre table (welded and hinged: spins), rods and lattices
femnet problem --fibres fibres3d.csv --capture 0.08 --crosslinks welded -o p3d.json
python -c "import json; p = json.load(open('p3d.json')); p['supports'] = [{'node': 0, 'fix': ['x', 'y', 'z', 'theta']}, {'node': 40, 'fix': ['x', 'y', 'z']}, {'node': 90, 'fix': ['x', 'y', 'z']}, {'node': 150, 'displacement': [0.001, 0.0, -0.002]}]; p['loads'] = [{'node': 20, 'force': [0.001, -0.002, 0.0005]}, {'node': 60, 'fibre': p['fibres'][0]['nodes'] and 0, 'force': [0.0, 0.0, 0.001]}]; p['loads'] = [p['loads'][0], {'node': 60, 'force': [0.0, 0.0, 0.001]}]; json.dump(p, open('p3d.json', 'w'))"
femnet solve p3d.json -o prob3d.npz --vtu prob3d.vtu
femnet network --dim 3 --L-over-lc 5 --box 2.1 --seed 1 -o rods.npz
femnet network --dim 3 --lattice sc --cells 3 --crosslinks welded -o sc.npz
femnet bulk --dim 3 --L-over-lc 5 --lambda-over-L 0.191 --box 2.1 -n 2 --seed 1 --csv -o bulk3d.txt > bulk3d.csv
femnet bulk --dim 3 --lattice sc --cells 3 --crosslinks welded -n 2 --seed 1 --csv > bulk_sc.csv
femnet bulk --L-over-lc 12 --lambda-over-L 0.191 --box 2.5 -n 2 --seed 4 -o bulk2d.txt > /dev/null
femnet greens --dim 3 --L-over-lc 5 --lambda-over-L 0.191 --box 2.1 -n 2 --sources 3 --seed 5 --radial-bins 4 --angular-bins 4 --batches 2 --workers 1 -q -o greens3d.h5
femnet greens --L-over-lc 12 --lambda-over-L 0.191 --box 2.5 -n 1 --sources 3 --seed 5 --radial-bins 5 --angular-bins 8 --cart-bins 4 --batches 2 --workers 1 --no-dipole -q -o greens_nodip.h5
# active loads, disc and box; large shear to npz and HDF5
femnet active --L-over-lc 12 --lambda-over-L 0.191 -n 2 --seed 6 --workers 1 -q --csv -o active.h5 > active.csv
femnet active --L-over-lc 12 --lambda-over-L 0.191 --box 2.5 -n 1 --seed 6 --kinds bond cell inclusion --workers 1 -q -o active_box.h5 --csv > active_box.csv
femnet shear --L-over-lc 10 --lambda-over-L 0.191 --box 2.2 -n 1 --seed 2 --strain-max 0.05 --steps 3 -o shear.npz > /dev/null
femnet shear --L-over-lc 10 --lambda-over-L 0.191 --box 2.2 -n 1 --seed 2 --strain-max 0.05 --steps 3 -q -o shear.h5 > /dev/null
