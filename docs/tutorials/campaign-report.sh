#!/usr/bin/env bash
# Tutorial "A campaign and its report" (docs/tutorials/campaign-report.md).
# Usage: bash docs/tutorials/campaign-report.sh [FOLDER]
# Everything it writes goes into FOLDER (default: a new temporary folder).
# tests/integration/test_tutorials.py runs it and checks what it writes.
set -euo pipefail

# --8<-- [start:setup]
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"   # docs/tutorials: the tutorial's files
out="${1:-$(mktemp -d)}"                                 # every output goes in here
mkdir -p "$out" && cd "$out"
cp "$here/small-campaign.toml" .
echo "working in $PWD"
# --8<-- [end:setup]

# --8<-- [start:run]
iadrc campaign small-campaign.toml --out campaign --quiet
ls campaign
# --8<-- [end:run]

# --8<-- [start:resume]
# the same command again: the finished chunk is reused, nothing is flown twice
iadrc campaign small-campaign.toml --out campaign --quiet > resume.txt
head -n 1 resume.txt
# --8<-- [end:resume]

# --8<-- [start:summary]
python - <<'EOF'
import json

summary = json.load(open("campaign/summary.json"))
print(f"{summary['campaign']}: {summary['runs']} runs, varied: {', '.join(summary['parameters'])}")
for label, c in summary["controllers"].items():
    lo, hi = c["wilson95"]
    roll = c["quantiles_ok"]["peak_roll_pitch_error_deg"]
    print(f"{label:14s} ok {c['ok']}/{c['runs']} ({100 * lo:.0f}-{100 * hi:.0f} %), "
          f"statuses {c['statuses']}, flown runs' peak roll/pitch error "
          f"p50 {roll['p50']:.1f} deg, p90 {roll['p90']:.1f} deg")
worst = summary["controllers"]["iadrc:robust"]["worst"][0]
print(f"worst IADRC run: {worst['run']}, {worst['status']} at {worst['stop_time']} s, "
      + ", ".join(f"{k} = {v:.3g}" for k, v in worst["parameters"].items()))   # m: x nominal
open("worst-run.txt", "w").write(f"{worst['run']}\n")
EOF
# --8<-- [end:summary]

# --8<-- [start:table]
python - <<'EOF'
import pandas as pd

runs = pd.read_parquet("campaign/runs.parquet")      # one row per run
# vehicle.m is the drawn factor (relative = true): the thrust-to-weight the vehicle flies at
runs["flown T/W"] = pd.cut(runs["vehicle.thrust_to_weight"] / runs["vehicle.m"],
                           [1.0, 1.5, 2.0, 2.5, 4.5])
print(runs.pivot_table(index="flown T/W", columns="controller", values="status",
                       aggfunc=lambda s: f"{(s == 'ok').sum()}/{len(s)} ok", observed=True))
EOF
# --8<-- [end:table]

# --8<-- [start:replay]
worst=$(cat worst-run.txt)
iadrc campaign replay campaign "$worst"      # exit 1 if it does not match its row
ls "campaign/replay-$worst"
# --8<-- [end:replay]
