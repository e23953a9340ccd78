"""The tuning benchmark (imported by ``benchmarks/run.py`` when present).

:func:`tune_benchmark` times the reference tuning job: all four IADRC units
on the tracking scenario (4 cases of 50 s), population 50, 50 generations,
i.e. 2500 candidates x 4 cases = 10 000 closed-loop runs, one batched
simulation per generation. Compilation is excluded (a warm-up run first); the
checkpoint goes to a temporary folder, as in a real run.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from .runner import TuneConfig, tune

__all__ = ["tune_benchmark"]


def tune_benchmark(population: int = 50, generations: int = 50, seed: int = 1) -> dict[str, float]:
    """Wall time of tuning the four IADRC units (default population 50, 50 generations).

    Parameters
    ----------
    population, generations, seed : int
        Budget and seed of the timed run.

    Returns
    -------
    dict
        ``{"tune_p50_g50_s": seconds}`` (the key names the default budget),
        plus ``"tune_best_opi"`` (the OPI reached, for the record).
    """
    # warm-up: compiles the controller step and the simulator for this signature
    tune(TuneConfig("iadrc", population=4, generations=1, seed=seed, units=("phi",)),
         progress=False)
    with tempfile.TemporaryDirectory() as tmp:
        cfg = TuneConfig("iadrc", population=population, generations=generations, seed=seed)
        t0 = time.perf_counter()
        res = tune(cfg, checkpoint=Path(tmp) / "bench.ckpt", progress=False)
        wall = time.perf_counter() - t0
    return {"tune_p50_g50_s": round(wall, 2), "tune_best_opi": round(res.best_opi, 4)}
