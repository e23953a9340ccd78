#!/usr/bin/env bash
# Tutorial "A first comparison on your own vehicle" (docs/tutorials/first-comparison.md).
# Usage: bash docs/tutorials/first-comparison.sh [FOLDER]
# Everything it writes goes into FOLDER (default: a new temporary folder).
# tests/integration/test_tutorials.py runs it and checks what it writes.
set -euo pipefail

# --8<-- [start:setup]
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"   # docs/tutorials: the tutorial's files
out="${1:-$(mktemp -d)}"                                 # every output goes in here
mkdir -p "$out" && cd "$out"
cp "$here/my-quad.toml" "$here/steps.toml" .
echo "working in $PWD"
# --8<-- [end:setup]

# --8<-- [start:vehicle]
iadrc vehicles my-quad.toml        # validates the file, then what follows from it
# --8<-- [end:vehicle]

# --8<-- [start:robust]
# the project's own preset, made for the paper's 0.964 kg airframe, on my-quad
rc=0
iadrc stability --preset robust --vehicle my-quad.toml --conditions realistic \
    > robust-stability.txt || rc=$?
grep -E '^\[|motor lag and the delay|verdict' robust-stability.txt
echo "exit $rc"                    # 0: every unit stable, 1: some unit is not
[ "$rc" -le 1 ]                    # 2 would be an invalid input: stop here
# --8<-- [end:robust]

# --8<-- [start:design]
iadrc design --vehicle my-quad.toml --conditions realistic --out my-quad-design.toml \
    | tee design.txt
# --8<-- [end:design]

# --8<-- [start:stability]
iadrc stability --preset my-quad-design.toml --vehicle my-quad.toml --conditions realistic \
    > stability.txt                # exit 1 (and the script stops) if a unit is unstable
grep -E '^\[|motor lag and the delay|verdict|units' stability.txt
# --8<-- [end:stability]

# --8<-- [start:simulate]
for kind in iadrc se3; do
    iadrc simulate steps.toml --controller "$kind" --preset my-quad-design.toml \
        --vehicle my-quad.toml --conditions realistic --out "sim-$kind"
done
# --8<-- [end:simulate]

# --8<-- [start:read]
python - <<'EOF'
import json

for kind in ("iadrc", "se3"):
    rows = json.load(open(f"sim-{kind}/metrics.json"))["rows"]
    roll = next(r for r in rows if r["case"] == "roll" and r["channel"] == "phi")
    climb = next(r for r in rows if r["case"] == "climb" and r["channel"] == "z")
    print(f"{kind:6s} roll step: overshoot {roll['overshoot_pct']:.2f} %, "
          f"settled (2 %) {roll['settling_s']:.2f} s after | "
          f"climb: overshoot {climb['overshoot_pct']:.2f} %, settled {climb['settling_s']:.2f} s")
EOF
# --8<-- [end:read]

# --8<-- [start:compare]
iadrc compare --vehicle my-quad.toml --conditions realistic --preset my-quad-design.toml \
    --out compare
# --8<-- [end:compare]
