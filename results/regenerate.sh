#!/usr/bin/env bash
# Regenerate every committed result from the repository's own problem files.
# Run from the repository root after `pip install .` (or with PYTHONPATH=src):
#   bash results/regenerate.sh
# Each folder is a lunge-ocp output folder (it holds the marker file), so --overwrite
# replaces it; nothing else is touched. The tag fits dominate the time (results/tags/summary.json
# records their wall time).
set -euo pipefail
cd "$(dirname "$0")/.."
run() { echo "+ lunge-ocp $*" >&2; lunge-ocp "$@"; }

# The paper's runs (Potvin et al. 2009) and REPORT.md.
run reproduce --problems problems/potvin2009 --out results/potvin2009 --overwrite --quiet
# Optimal lunges, their checks, variants and REPORT.md.
run ocp-report --problems problems/ocp --out results/ocp --overwrite --quiet
# Sweeps and sensitivity studies.
for s in kdp_range shove_gains_map sobol_1040 ocp_vs_speed; do
  run sweep "problems/sweeps/$s.yaml" --out "results/sweeps/$s" --overwrite
done
run sensitivity problems/potvin2009/run1040.yaml --check --out results/sweeps/sensitivity_1040 --overwrite
run sensitivity problems/potvin2009/run1041.yaml --check --out results/sweeps/sensitivity_1041 --overwrite
run sensitivity problems/ocp/min_energy_shove.yaml --out results/sweeps/sensitivity_min_energy_shove --overwrite
run species-scaling problems/sweeps/species_scaling.yaml --out results/sweeps/species_scaling --overwrite
# The BLFm fitted to the 112 tagged blue-whale lunges as a user types it (the template's
# variants and baselines, every scheme), each fitted lunge against its minimum-energy optimum
# (--compare-optimal), and results/tags/REPORT.md with the fit profiled over fixed τ.
run fit-records problems/tags/blue_whale_fit.yaml problems/tags/blue_whale_lunges.csv \
  --compare-optimal --out results/tags --overwrite
run fit-report results/tags --time-scales 0.45,0.531,0.64,0.749,0.9,1.1
# The compiled and numpy back-ends against each other (results/backends.json).
echo "+ lunge-ocp check-backends --samples 20000 --seed 1 > results/backends.json" >&2
lunge-ocp check-backends --samples 20000 --seed 1 --quiet > results/backends.json
# Timings of this machine (results/bench.json; the docs' benchmark tables are read from it).
echo "+ lunge-ocp bench --baseline --fits-lunges 0 > results/bench.json" >&2
lunge-ocp bench --baseline --fits-lunges 0 > results/bench.json
# The generated blocks of README.md and of the documentation site read the files above.
python docs/update_tables.py
