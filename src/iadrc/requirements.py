"""Flight requirements of scenario and campaign files, and their robustness per run.

A scenario or campaign file may hold ``requirements``: a list of formulas
(named ``r1``, ``r2``, ... in order) or a table of named ones::

    requirements = ["always[1, 50] (abs(phi - phi_ref) < 2 deg)", "always (altitude > 0.3)"]

    [requirements]
    settle = "eventually[0, 3] always (abs(z - z_ref) < 5 cm)"
    floor = "always (altitude > 0.3)"

Each is a signal temporal logic formula (:mod:`iadrc.stl`) over the signals
of :data:`SIGNALS`, in SI units (angles in rad, ``z`` and ``altitude`` the
height above the start, positive up); a number may carry a unit (``2 deg``,
``5 cm``). Each run gets each requirement's *robustness degree*: positive
when the run meets it, by that margin; negative when it misses it. A
requirement is *met* when its robustness is ``>= 0``.

A run that stopped (a crash, a limit, a non-finite state) is judged on what
it flew when the requirement's horizon (:attr:`iadrc.stl.Formula.horizon`)
ends before the stop; otherwise it misses the requirement with robustness
``-inf``: a crashed flight meets no requirement about what comes after.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import ConfigError, config_error
from .stl import UNITS, Formula, STLSyntaxError, parse, robustness
from .vocab import CHANNELS, DISTURBANCE_NAMES, ROTOR_SPEED_NAMES, STATE_NAMES, WRENCH_NAMES

__all__ = ["Requirement", "SIGNALS", "parse_requirements", "evaluate", "series_needed",
           "to_unit", "requirement_column", "REQUIREMENT_PREFIX"]

#: Largest number of requirements in one file.
MAX_REQUIREMENTS = 64
#: Longest formula, characters.
MAX_FORMULA_CHARS = 2000
#: Column prefix of a requirement's robustness in a campaign's run table.
REQUIREMENT_PREFIX = "robustness_"
_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_-]{0,63}\Z")


def _signals() -> dict[str, tuple[str, str]]:
    """Signal name -> (series it needs, what it is)."""
    s: dict[str, tuple[str, str]] = {"t": ("", "time, s")}
    for ch in CHANNELS:
        what = "altitude, m (up)" if ch == "z" else ("rad" if ch in ("phi", "theta", "psi")
                                                    else "m (NED)")
        s[ch] = ("states", what)
        s[f"{ch}_ref"] = ("refs", f"reference of {ch}")
        s[f"e_{ch}"] = ("refs", f"{ch}_ref - {ch}")
    s["altitude"] = ("states", "= z")
    for n in STATE_NAMES:
        s.setdefault(n, ("states", "body velocity, m/s" if n in "uvw" else "body rate, rad/s"))
    s["tilt"] = ("states", "angle of the thrust axis from vertical, rad")
    for n in WRENCH_NAMES:
        s[n] = ("commands", "applied wrench, N or N m")
        s[f"cmd_{n}"] = ("commanded", "commanded wrench (realistic worlds), N or N m")
    for n in DISTURBANCE_NAMES:
        s[n] = ("disturbances", "wind disturbance, N or N m")
    for n in ROTOR_SPEED_NAMES:
        s[n] = ("rotor_speeds", "rotor speed (worlds with rotors), rad/s")
    for n in STATE_NAMES:
        s[f"meas_{n}"] = ("measurements", "measured state as the controller got it (NED)")
    return s


#: The signals a requirement may name: name -> (the recorded series it needs, meaning).
#: A dotted name (``phi.z3``) is one of the controller's internal signals.
SIGNALS: Mapping[str, tuple[str, str]] = _signals()


def _known(name: str) -> bool:
    return name in SIGNALS or "." in name


_KNOWN_TEXT = ("x, y, z (altitude, up), phi, theta, psi, their <name>_ref and e_<name>, "
               "altitude, tilt, t, u, v, w, p, q, r, f_t, tau_x, tau_y, tau_z, cmd_<wrench>, "
               "omega_1..omega_4, f_wx.., meas_<state>, or a controller signal such as "
               "phi.z3")


@dataclass(frozen=True)
class Requirement:
    """One named requirement.

    Attributes
    ----------
    name : str
        Its name (``r1``, ... for a list entry): the column
        ``robustness_<name>`` of a campaign's run table.
    text : str
        The formula as written.
    formula : iadrc.stl.Formula
        Parsed.
    """

    name: str
    text: str
    formula: Formula = field(compare=False, repr=False)

    @property
    def unit(self) -> str:
        """The unit its robustness is shown in (the formula's, or SI)."""
        return self.formula.unit or ""

    def to_dict(self) -> str:
        """The formula (the file entry)."""
        return self.text


def _one(where: str, name: str, text: Any) -> Requirement:
    if not isinstance(text, str):
        raise config_error(where, text, "a formula in signal temporal logic (a string)")
    if len(text) > MAX_FORMULA_CHARS:
        raise config_error(where, text[:40] + "...", f"a formula of at most "
                           f"{MAX_FORMULA_CHARS} characters")
    try:
        formula = parse(text, _known, _KNOWN_TEXT)
    except STLSyntaxError as exc:
        raise config_error(where, text, f"{exc}") from None
    return Requirement(name, text, formula)


def parse_requirements(where: str, value: Any) -> tuple[Requirement, ...]:
    """A file's ``requirements`` entry, checked.

    Parameters
    ----------
    where : str
        The key, for messages (``"requirements"``).
    value : list of str, or dict of str to str
        Formulas (named ``r1``, ``r2``, ...) or named formulas.

    Returns
    -------
    tuple of Requirement

    Raises
    ------
    ConfigError
        Naming the entry, the formula and the character position of a syntax
        error or an unknown signal.
    """
    if isinstance(value, list):
        items = [(f"r{i + 1}", f"{where}[{i}]", v) for i, v in enumerate(value)]
    elif isinstance(value, dict):
        items = []
        for k, v in value.items():
            if not isinstance(k, str) or not _NAME.match(k):
                raise config_error(f"{where}.{k}", v, "a name of letters, digits, _ and - "
                                   "(starting with a letter, at most 64 characters)")
            items.append((k, f"{where}.{k}", v))
    else:
        raise config_error(where, value, "a list of formulas, or a table of named formulas")
    if len(items) > MAX_REQUIREMENTS:
        raise config_error(where, f"{len(items)} formulas", f"at most {MAX_REQUIREMENTS}")
    return tuple(_one(w, n, v) for n, w, v in items)


def merge(*groups: tuple[Requirement, ...], where: str = "requirements"
          ) -> tuple[Requirement, ...]:
    """Requirements of several files in one tuple; one name, one formula.

    Raises
    ------
    ConfigError
        When one name holds two different formulas.
    """
    out: dict[str, Requirement] = {}
    for group in groups:
        for r in group:
            if r.name in out and out[r.name].text != r.text:
                raise config_error(f"{where}.{r.name}", r.text,
                                   f"one formula per name (it is also {out[r.name].text!r}; "
                                   "a list's entries are named r1, r2, ... in every file: name "
                                   "them in a [requirements] table)")
            out.setdefault(r.name, r)
    return tuple(out.values())


def series_needed(reqs: tuple[Requirement, ...] | list[Requirement]) -> set[str]:
    """The recorded series (:data:`iadrc.sim.engine.RECORD_SERIES_WORLD`) the requirements read."""
    need = set()
    for r in reqs:
        for s in r.formula.signals:
            need.add(SIGNALS[s][0] if s in SIGNALS else "signals")
    need.discard("")
    return need


def requirement_column(name: str) -> str:
    """The run-table column of a requirement's robustness."""
    return REQUIREMENT_PREFIX + name


def _indexed() -> dict[str, tuple[str, int]]:
    """Signals that are one column of a recorded series: name -> (series, column)."""
    out = {n: ("states", i) for i, n in enumerate(STATE_NAMES) if n not in CHANNELS}
    for prefix, series, names in (("", "commands", WRENCH_NAMES),
                                  ("cmd_", "commanded", WRENCH_NAMES),
                                  ("", "disturbances", DISTURBANCE_NAMES),
                                  ("", "rotor_speeds", ROTOR_SPEED_NAMES),
                                  ("meas_", "measurements", STATE_NAMES)):
        out.update({prefix + n: (series, i) for i, n in enumerate(names)})
    return out


_INDEXED = _indexed()


def _need(res: Any, req: Requirement, series: str, name: str) -> np.ndarray:
    """A recorded series of ``res``, or the error naming the requirement and the signal."""
    a = getattr(res, series, None)
    if a is None or a.shape[1] != res.t.shape[0]:
        why = ("the run has no rotors or sensors (an ideal world)"
               if series in ("rotor_speeds", "commanded", "measurements")
               else "the series was not recorded")
        raise ConfigError(f"requirement {req.name!r}: signal {name!r} needs the "
                          f"{series!r} series, which this run does not have ({why})")
    return a


def _channel(res: Any, req: Requirement, name: str) -> np.ndarray | None:
    """A channel's output, reference or error (None: not a channel signal)."""
    from .sim.signals import output, reference

    if name == "altitude" or name in CHANNELS:
        _need(res, req, "states", name)
        return output(res, "z" if name == "altitude" else name)
    if name.endswith("_ref") and name[:-4] in CHANNELS:
        _need(res, req, "refs", name)
        return reference(res, name[:-4])
    if name.startswith("e_") and name[2:] in CHANNELS:
        _need(res, req, "refs", name)
        return reference(res, name[2:]) - output(res, name[2:])
    return None


def _environment(res: Any, req: Requirement) -> Callable[[str], np.ndarray]:
    def env(name: str) -> np.ndarray:
        if name == "t":
            return res.t[None, :]
        ch = _channel(res, req, name)
        if ch is not None:
            return ch
        if name == "tilt":
            st = _need(res, req, "states", name)
            c = np.cos(st[:, :, STATE_NAMES.index("phi")]) * \
                np.cos(st[:, :, STATE_NAMES.index("theta")])
            return np.arccos(np.clip(c, -1.0, 1.0))
        if name in _INDEXED:
            series, i = _INDEXED[name]
            return _need(res, req, series, name)[:, :, i]
        _need(res, req, "signals", name)
        if name not in res.signal_names:
            raise ConfigError(f"requirement {req.name!r}: no controller signal {name!r} in "
                              f"this run; its signals: {', '.join(res.signal_names)}")
        return res.signal(name)

    return env


def evaluate(reqs: tuple[Requirement, ...] | list[Requirement], res: Any
             ) -> dict[str, np.ndarray]:
    """Robustness of each requirement on each run of a result.

    Parameters
    ----------
    reqs : sequence of Requirement
    res : iadrc.sim.SimResult
        A (batched) result recording the series the requirements read
        (:func:`series_needed`).

    Returns
    -------
    dict of str to ndarray, shape (n_runs,)
        Per requirement name: the robustness of each run in SI units
        (:func:`to_unit` converts to the requirement's own); ``-inf`` for a
        run that stopped before the requirement's horizon.

    Raises
    ------
    ConfigError
        When a signal is missing from the result (named with the requirement).
    """
    t = np.asarray(res.t, dtype=np.float64)
    n, k = int(res.status.shape[0]), int(t.shape[0])
    dt = float(t[1] - t[0]) if k > 1 else 1.0
    out: dict[str, np.ndarray] = {}
    stop = np.asarray(res.stop_time, dtype=np.float64)
    stopped = np.asarray(res.status) != 0
    for r in reqs:
        with np.errstate(invalid="ignore"):
            rho = robustness(r.formula, _environment(res, r), n, k, dt)
        late = stopped & ~(r.formula.horizon < stop - t[0])
        rho = np.where(late | np.isnan(rho), -math.inf, rho)
        out[r.name] = rho
    return out


def to_unit(req: Requirement, rho: np.ndarray | float) -> np.ndarray | float:
    """A robustness (SI) in the requirement's unit (:attr:`Requirement.unit`)."""
    return rho / UNITS[req.unit] if req.unit else rho
