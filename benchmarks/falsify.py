"""Falsification against plain Monte Carlo where violations are rare: runs to the first one.

On campaigns/falsify/rare-tilt.toml (requirement ``tilt``: never past 20 deg on an 8 deg
roll step, over payload, motor lag, sensor noise and delay), for each controller:

* the share of the box that violates it, from ``--mc`` plain Monte Carlo runs;
* for ``--seeds`` seeds, the runs CMA-ES and plain Monte Carlo fly until the first
  violation, each with a budget of ``--budget`` runs (a search that finds none counts
  as the budget, and is reported as not found).

The last line is JSON: per controller the violation rate, the median runs to the first
violation of each method, how many seeds found one, and their ratio (Monte Carlo over
CMA-ES, measured in the same run).

    python benchmarks/falsify.py [--seeds 20] [--budget 400] [--mc 5000]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from iadrc.campaign import load_campaign
from iadrc.falsify import falsify

SPEC = Path(__file__).resolve().parents[1] / "campaigns" / "falsify" / "rare-tilt.toml"


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--budget", type=int, default=400)
    ap.add_argument("--mc", type=int, default=5000)
    ap.add_argument("--requirement", default="tilt")
    args = ap.parse_args(argv)
    spec = load_campaign(SPEC)
    req = next(r for r in spec.all_requirements() if r.name == args.requirement)
    out: dict[str, object] = {"campaign": spec.name, "requirement": req.text,
                              "budget": args.budget, "seeds": args.seeds}
    t0 = time.perf_counter()
    for kind in spec.controllers:
        mc = falsify(spec, req, kind, "robust", budget=args.mc, method="random",
                     population=200, seed=10_000, worst=True)
        rho = np.concatenate([g.robustness for g in mc.generations])
        rate = float((rho < 0).mean())
        first: dict[str, list[int | None]] = {"cmaes": [], "random": []}
        for seed in range(args.seeds):
            for method in first:
                s = falsify(spec, req, kind, "robust", budget=args.budget, method=method,
                            seed=seed)
                first[method].append(s.runs_to_first_violation)
        row: dict[str, object] = {"violation_rate": round(rate, 5), "mc_runs": int(rho.size)}
        for method, runs in first.items():
            counted = [r if r is not None else args.budget for r in runs]
            row[f"{method}_found"] = sum(r is not None for r in runs)
            row[f"{method}_median_runs"] = statistics.median(counted)
            row[f"{method}_runs"] = runs
        row["random_over_cmaes"] = round(row["random_median_runs"]  # type: ignore[operator]
                                         / row["cmaes_median_runs"], 2)
        out[kind] = row
        print(f"{kind:>6}: violation rate {100 * rate:.2f} % of {rho.size} MC runs; runs to "
              f"the first violation (median of {args.seeds} seeds, budget {args.budget}): "
              f"CMA-ES {row['cmaes_median_runs']} ({row['cmaes_found']} found), "
              f"Monte Carlo {row['random_median_runs']} ({row['random_found']} found)",
              file=sys.stderr)
    out["wall_s"] = round(time.perf_counter() - t0, 1)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
