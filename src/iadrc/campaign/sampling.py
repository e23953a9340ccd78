"""Distributions, samplers and the Wilson interval of a campaign.

Every draw is a point of the unit cube mapped through each distribution's
inverse cumulative distribution function (:meth:`Distribution.ppf`): the
sampler only decides where the points of the cube fall (independent uniform
draws, a scrambled Sobol sequence, or a Latin hypercube, the last two from
:mod:`scipy.stats.qmc`), and the distributions only decide what a point
means. All points of a campaign are drawn at once from its seed, before any
run, so a sample is the same whatever the chunking, the number of workers or
the machine.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import stats
from scipy.stats import qmc

from .. import validate
from ..errors import config_error

__all__ = ["DISTRIBUTIONS", "SAMPLERS", "Distribution", "draw_unit", "wilson_interval"]

#: Distribution names of a campaign file's ``[vary]`` entries.
DISTRIBUTIONS = ("uniform", "normal", "lognormal", "truncnormal", "choice", "fixed")

#: Samplers of the unit cube: plain Monte Carlo, scrambled Sobol, Latin hypercube.
SAMPLERS = ("random", "sobol", "lhs")

_KEYS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    # dist: (required keys, optional keys) besides "dist" and "relative"
    "uniform": (("low", "high"), ()),
    "normal": (("mean", "std"), ()),
    "lognormal": (("median", "sigma"), ()),
    "truncnormal": (("mean", "std", "low", "high"), ()),
    "choice": (("values",), ()),
    "fixed": (("value",), ()),
}


@dataclass(frozen=True)
class Distribution:
    """One varied parameter's distribution.

    Parameters
    ----------
    dist : str
        One of :data:`DISTRIBUTIONS`: ``uniform`` on ``[low, high]``;
        ``normal`` (``mean``, ``std``); ``lognormal`` (``median``, ``sigma``:
        ``median exp(sigma N(0, 1))``); ``truncnormal`` (``mean``, ``std``
        cut to ``[low, high]``); ``choice`` (equally likely ``values``);
        ``fixed`` (always ``value``).
    args : dict
        The numbers named above.
    relative : bool
        True: the value drawn multiplies the parameter's nominal value (a
        factor, e.g. ``uniform 0.5..1.5`` for mass +-50 %); False: it replaces it.
    """

    dist: str
    args: tuple[tuple[str, Any], ...]
    relative: bool = False

    @property
    def kw(self) -> dict[str, Any]:
        """The arguments as a dict."""
        return dict(self.args)

    @property
    def random(self) -> bool:
        """True when the value varies (every distribution but ``fixed``)."""
        return self.dist != "fixed"

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """Map points of the unit interval to values (the inverse CDF).

        Parameters
        ----------
        u : ndarray, shape (n,)
            Points in [0, 1).

        Returns
        -------
        ndarray, shape (n,)
            Values of the distribution (float64).
        """
        a = self.kw
        u = np.asarray(u, dtype=np.float64)
        if self.dist == "uniform":
            return a["low"] + (a["high"] - a["low"]) * u
        if self.dist == "normal":
            return a["mean"] + a["std"] * stats.norm.ppf(u)
        if self.dist == "lognormal":
            return a["median"] * np.exp(a["sigma"] * stats.norm.ppf(u))
        if self.dist == "truncnormal":
            lo = (a["low"] - a["mean"]) / a["std"]
            hi = (a["high"] - a["mean"]) / a["std"]
            return a["mean"] + a["std"] * stats.truncnorm.ppf(u, lo, hi)
        if self.dist == "choice":
            vals = np.asarray(a["values"], dtype=np.float64)
            return vals[np.minimum((u * len(vals)).astype(np.int64), len(vals) - 1)]
        return np.full(u.shape, float(a["value"]))

    def support(self) -> tuple[float, float]:
        """The smallest and largest value it can give (may be infinite)."""
        a = self.kw
        if self.dist in ("uniform", "truncnormal"):
            return float(a["low"]), float(a["high"])
        if self.dist == "normal":
            return -math.inf, math.inf
        if self.dist == "lognormal":
            return 0.0, math.inf
        vals = a["values"] if self.dist == "choice" else [a["value"]]
        return float(min(vals)), float(max(vals))

    @classmethod
    def from_value(cls, where: str, v: Any) -> Distribution:
        """Build from a campaign file's entry: a number (fixed) or a table with ``dist``.

        Raises
        ------
        ConfigError
            Naming ``where`` and the key: unknown distribution, missing or
            extra keys, non-finite numbers, ``low >= high``, a non-positive
            ``std``/``sigma``/``median``, an empty ``values`` list.
        """
        if not isinstance(v, dict):
            x = validate.real(where, v, "a number (a fixed value) or a table with dist = one "
                              f"of {list(DISTRIBUTIONS)}")
            return cls("fixed", (("value", x),))
        dist = v.get("dist")
        if dist not in _KEYS:
            raise config_error(f"{where}.dist", dist, f"one of {list(DISTRIBUTIONS)}")
        req, opt = _KEYS[dist]
        validate.table(where, v, ("dist", "relative", *req, *opt), ("dist", *req))
        rel = v.get("relative", False)
        if not isinstance(rel, bool):
            raise config_error(f"{where}.relative", rel, "true or false")
        args: dict[str, Any] = {}
        for k in req:
            if k == "values":
                vals = v[k]
                if not isinstance(vals, list) or not vals:
                    raise config_error(f"{where}.values", vals, "a non-empty list of numbers")
                args[k] = tuple(validate.real(f"{where}.values[{i}]", x, "a finite number")
                                for i, x in enumerate(vals))
            else:
                args[k] = validate.real(f"{where}.{k}", v[k], "a finite number")
        for k in ("std", "sigma", "median"):
            if k in args and not args[k] > 0:
                raise config_error(f"{where}.{k}", args[k], "a positive finite number")
        if "low" in args and not args["low"] < args["high"]:
            raise config_error(f"{where}.high", args["high"],
                               f"a number above low = {args['low']:g}")
        return cls(dist, tuple(args.items()), rel)

    def to_dict(self) -> Any:
        """The campaign-file entry it was built from."""
        if self.dist == "fixed" and not self.relative:
            return self.kw["value"]
        d: dict[str, Any] = {"dist": self.dist, **{k: list(x) if isinstance(x, tuple) else x
                                                   for k, x in self.args}}
        if self.relative:
            d["relative"] = True
        return d


def draw_unit(sampler: str, n: int, d: int, seed: int) -> np.ndarray:
    """``n`` points of the unit cube ``[0, 1)^d`` for ``sampler``.

    Parameters
    ----------
    sampler : str
        ``random`` (independent uniforms from numpy's PCG64), ``sobol``
        (scrambled Sobol, :class:`scipy.stats.qmc.Sobol`; balanced when ``n``
        is a power of 2, and without scipy's warning otherwise) or ``lhs``
        (:class:`scipy.stats.qmc.LatinHypercube`).
    n, d : int
        Number of points and dimensions (``d = 0`` gives shape (n, 0)).
    seed : int
        Seed (>= 0): the same seed gives the same points on every machine.

    Returns
    -------
    ndarray, shape (n, d)
    """
    if sampler not in SAMPLERS:
        raise config_error("sampler", sampler, f"one of {list(SAMPLERS)}")
    if d == 0:
        return np.zeros((n, 0))
    rng = np.random.default_rng(seed)
    if sampler == "random":
        return rng.random((n, d))
    engine: Any = (qmc.Sobol(d, scramble=True, rng=rng) if sampler == "sobol"
                   else qmc.LatinHypercube(d, rng=rng))
    with warnings.catch_warnings():
        # scipy warns when n is not a power of 2; the points are still a scrambled Sobol
        # sequence (without the balance, as the docstring says), and a Python warning on
        # stderr is not how the command talks to its user
        warnings.filterwarnings("ignore", message="The balance properties of Sobol",
                                category=UserWarning)
        return np.asarray(engine.random(n), dtype=np.float64)


def wilson_interval(successes: int, n: int, z: float = 1.959963984540054
                    ) -> tuple[float, float]:
    """Wilson score interval of a success rate (95 % by default).

    ``(p + z^2/2n -+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n)`` with
    ``p = successes / n`` (Wilson 1927).

    Parameters
    ----------
    successes, n : int
        Successful runs and runs (``0 <= successes <= n``).
    z : float
        Normal quantile of the confidence level (1.96 for 95 %).

    Returns
    -------
    tuple of float
        ``(low, high)`` in [0, 1]; ``(0, 1)`` for ``n = 0``.
    """
    if n <= 0:
        return 0.0, 1.0
    p = successes / n
    z2 = z * z
    centre = p + z2 / (2 * n)
    half = z * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    den = 1 + z2 / n
    return max(0.0, (centre - half) / den), min(1.0, (centre + half) / den)
