#!/usr/bin/env bash
# Run the python-control comparison: python side first (writes
# benches/compare/python-results.json), then the flexloop side, which prints
# both figures and the ratios. Not part of CI. Takes about 5–10 minutes.
#   bash benches/compare/run.sh [--budget SECONDS] [--maxiter N] [--no-design]
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$root"
out="${FLEXLOOP_PY_JSON:-$root/benches/compare/python-results.json}"
python3 -c "import control, scipy" || { echo "run.sh: needs python3 with control and scipy (pip install control scipy)" >&2; exit 2; }
python3 benches/compare/compare.py --out "$out" "$@"
FLEXLOOP_PY_JSON="$out" cargo bench -p design --bench compare_python
