"""The paper's claims, checked against the metric rows of a study.

Each claim of the paper (section 6) becomes a check with an explicit threshold
(:data:`CLAIM_LIMITS`, the project's choice); a run that stopped fails every
claim it enters; a claim whose scenario or controllers were not run is None.

Besides the verdict and the long ``measured`` text, each check names its key
figure (:attr:`Claim.key`): the one comparison that decides it. For a claim
that failed, the figure furthest on the failing side of its threshold or
comparison (or the run that stopped); for one that held, the figure closest to
failing, i.e. the claim's margin. "Furthest" and "closest" are read as the
ratio of the figure to its threshold or to the other controller's figure.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass
from types import MappingProxyType
from typing import Any, NamedTuple

from ..vocab import ANGLE_CHANNELS, KINDS

__all__ = ["CLAIM_LIMITS", "PAPER_SCENARIOS", "Claim", "evaluate_claims"]

#: The PID baselines (every kind but the IADRC).
_PIDS: tuple[str, ...] = tuple(k for k in KINDS if k != "iadrc")
#: The paper's study cases (section 6): the scenarios the claims are checked on.
PAPER_SCENARIOS: tuple[str, ...] = ("tracking", "disturbance", "mass", "decoupling")

#: Thresholds that turn the paper's claims into checks (the project's choice).
CLAIM_LIMITS: Mapping[str, float] = MappingProxyType({
    "tracking_settling_s": 3.0,      # IADRC 2 % settling time of every eq. (29) step, s
    "tracking_overshoot_pct": 5.0,   # IADRC overshoot of every eq. (29) step, %
    "disturbance_pid_pct": 200.0,    # PID peaks under the torques exceed this, % of 10 deg
    "disturbance_iadrc_pct": 25.0,   # IADRC peaks under the torques stay below this, %
    "mass_error_pct": 2.0,           # IADRC altitude error after +100 % mass, % of setpoint
    "decoupling_deg": 1.0,           # IADRC coupling in the decoupling case, deg
})


@dataclass
class Claim:
    """One of the paper's claims, checked against the measurements.

    Attributes
    ----------
    id : str
        Short identifier (``"tracking"``, ``"itae"``, ``"disturbance_pid"``,
        ``"disturbance_iadrc"``, ``"mass_error"``, ``"mass_pid"``,
        ``"decoupling"``, ``"opi"``).
    claim : str
        The claim as checked (thresholds of :data:`CLAIM_LIMITS` included).
    source : str
        Where the paper makes it.
    preset : str
        Preset of the measurements.
    measured : str
        What was measured.
    held : bool or None
        True or False, None when not checked (scenario or controllers not run).
    key : str
        The figure that decides the verdict, compactly (``"IADRC 0.524 %"``,
        ``"phi: IADRC 12.2 % vs LPID 175 %"``, ``"IADRC stopped (tilt_limit
        at 9.21 s)"``, ``"not run"``); numbers as ``measured`` prints them.
    name : str
        Short name of the claim (thresholds included) for a grid's row.
    """

    id: str
    claim: str
    source: str
    preset: str
    measured: str
    held: bool | None
    key: str = ""
    name: str = ""

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe mapping of the fields."""
        return asdict(self)


def _fmt(v: float | None, unit: str = "") -> str:
    return "n/a" if v is None else f"{v:.3g}{unit}"


#: Key text of a claim that was not checked.
_NOT_RUN = "not run"


class _Checked(NamedTuple):
    """What a claim check returns: the verdict, the long text and the key figure."""

    held: bool | None
    measured: str
    key: str = _NOT_RUN


#: How far a figure is towards failing (>= 1: past its threshold), ties by the second term.
_Severity = tuple[float, float]


def _ratio(a: float | None, b: float | None) -> float:
    """``a / b``, the severity of "a must stay below b" (inf when a figure is missing)."""
    if a is None or b is None:
        return math.inf
    if b <= 0:
        return math.inf if a > 0 else 1.0
    return a / b


def _worst(cands: Iterable[tuple[_Severity, str]]) -> str:
    """The text of the most severe candidate (the first of equals)."""
    return max(cands, key=lambda c: c[0])[1]


def _versus(label: str, mine: float | None, others: Mapping[str, float | None],
            unit: str = "") -> tuple[_Severity, str]:
    """The IADRC's figure against the lowest of ``others`` (kind to figure), lower is better."""
    if mine is None:
        return (math.inf, 0.0), f"{label}IADRC n/a"
    vals = {k: v for k, v in others.items() if v is not None}
    missing = [k for k in others if k not in vals]
    if missing:
        return (math.inf, 0.0), f"{label}{missing[0].upper()} n/a"
    best = min(vals, key=vals.__getitem__)
    return ((_ratio(mine, vals[best]), 0.0),
            f"{label}IADRC {_fmt(mine, unit)} vs {best.upper()} {_fmt(vals[best], unit)}")


def _short_labels(labels: Iterable[str]) -> dict[str, str]:
    """``"case/channel"`` labels as the channel alone when a single case is involved."""
    labels = list(labels)
    cases = {c.split("/", 1)[0] for c in labels}
    if len(cases) == 1 and all("/" in c for c in labels):
        return {c: c.split("/", 1)[1] for c in labels}
    return {c: c for c in labels}


class _Rows:
    """Rows of one preset indexed for the claim checks."""

    def __init__(self, rows: Iterable[Mapping[str, Any]], preset: str) -> None:
        self.rows = [r for r in rows if r.get("preset") == preset]

    def of(self, scenario: str, **kw: Any) -> list[Mapping[str, Any]]:
        return [r for r in self.rows if r.get("scenario") == scenario
                and all(r.get(k) == v for k, v in kw.items())]

    def kinds(self, scenario: str) -> set[str]:
        return {r["controller"] for r in self.of(scenario)}


def _stopped(rows: Iterable[Mapping[str, Any]]) -> list[str]:
    seen = []
    for r in rows:
        if r.get("status") not in (None, "ok"):
            s = f"{r['controller']} {r['scenario']}/{r['case']} ({r['status']})"
            if s not in seen:
                seen.append(s)
    return seen


def _stop_key(rows: Iterable[Mapping[str, Any]]) -> str:
    """``"IADRC stopped (tilt_limit at 9.21 s)"`` for the first run that stopped, ``+n`` more."""
    runs = {(r["controller"], r["scenario"], r["case"]): r["status"] for r in rows
            if r.get("status") not in (None, "ok")}
    (kind, _, _), status = next(iter(runs.items()))
    more = f" +{len(runs) - 1} more" if len(runs) > 1 else ""
    return f"{kind.upper()} stopped ({status}){more}"


def _verdict(rows: list[Mapping[str, Any]], held: bool | None, measured: str, key: str
             ) -> _Checked:
    """Apply "a stopped run fails the claims it enters" (the stop is then the key figure)."""
    stopped = _stopped(rows)
    if stopped:
        return _Checked(False, measured + "; stopped: " + ", ".join(stopped), _stop_key(rows))
    return _Checked(held, measured, key)


def _step_severity(ch: str, ts: float | None, os_: float | None, settled: bool
                   ) -> tuple[_Severity, str]:
    """Key candidate of one tracked step: a step that never settled is the worst."""
    lim_t, lim_o = CLAIM_LIMITS["tracking_settling_s"], CLAIM_LIMITS["tracking_overshoot_pct"]
    r_o = _ratio(os_, lim_o)
    if not settled or ts is None:
        return (math.inf, r_o), f"{ch} not settled, overshoot {_fmt(os_, ' %')}"
    r_t = _ratio(ts, lim_t)
    if r_o > r_t:
        return (r_o, 0.0), f"{ch} overshoot {_fmt(os_, ' %')}"
    return (r_t, 0.0), f"{ch} settling {_fmt(ts, ' s')}"


def _claim_tracking(ix: _Rows) -> _Checked:
    rows = [r for r in ix.of("tracking", controller="iadrc") if r.get("n_steps")]
    if not rows:
        return _Checked(None, "tracking scenario not run with the IADRC")
    lim_t, lim_o = CLAIM_LIMITS["tracking_settling_s"], CLAIM_LIMITS["tracking_overshoot_pct"]
    parts, held, cands = [], True, []
    for r in rows:
        ts, os_ = r.get("settling_s"), r.get("overshoot_pct")
        good = bool(r.get("settled")) and ts is not None and ts <= lim_t \
            and os_ is not None and os_ <= lim_o
        held &= good
        parts.append(f"{r['channel']}: settling {_fmt(ts, ' s')}, overshoot {_fmt(os_, ' %')}")
        cands.append(_step_severity(r["channel"], ts, os_, bool(r.get("settled"))))
    return _verdict(rows, held, "worst step per channel: " + "; ".join(parts), _worst(cands))


def _claim_itae(ix: _Rows) -> _Checked:
    tracked = [r for r in ix.of("tracking", controller="iadrc") if r.get("n_steps")]
    if not tracked or not set(_PIDS) <= ix.kinds("tracking"):
        return _Checked(None, "tracking scenario not run with the IADRC and both PIDs")
    parts, held, entered, cands = [], True, [], []
    for r in tracked:
        vals = {}
        for k in ("iadrc", *_PIDS):
            got = ix.of("tracking", case=r["case"], channel=r["channel"], controller=k)
            entered += got
            vals[k] = got[0].get("itae") if got else None
        mine, pids = vals["iadrc"], [vals[k] for k in _PIDS]
        good = mine is not None and all(v is not None and mine < v for v in pids)
        held &= good
        parts.append(f"{r['channel']}: " + ", ".join(f"{k} {_fmt(v)}" for k, v in vals.items()))
        cands.append(_versus(f"{r['channel']}: ", mine, {k: vals[k] for k in _PIDS}))
    return _verdict(entered, held, "ITAE (m s^2, rad s^2): " + "; ".join(parts), _worst(cands))


def _disturbance_peaks(ix: _Rows) -> tuple[dict[str, dict[str, float | None]], list]:
    rows = [r for r in ix.of("disturbance") if r["channel"] in ANGLE_CHANNELS]
    peaks: dict[str, dict[str, float | None]] = {}
    for r in rows:
        peaks.setdefault(r["controller"], {})[f"{r['case']}/{r['channel']}"] = \
            r.get("peak_error_pct")
    return peaks, rows


def _claim_disturbance_pid(ix: _Rows) -> _Checked:
    peaks, rows = _disturbance_peaks(ix)
    pids = [k for k in _PIDS if k in peaks]
    if not pids:
        return _Checked(None, "disturbance scenario not run with a PID")
    lim = CLAIM_LIMITS["disturbance_pid_pct"]
    vals = [v for k in pids for v in peaks[k].values()]
    held = all(v is not None and v > lim for v in vals)
    measured = "; ".join(f"{k}: " + ", ".join(f"{c} {_fmt(v, ' %')}" for c, v in peaks[k].items())
                         for k in pids)
    # "must exceed lim": the lowest peak decides
    short = _short_labels(c for k in pids for c in peaks[k])
    key = _worst(((_ratio(lim, v) if v is not None else math.inf, 0.0),
                  f"{k.upper()} {short[c]} {_fmt(v, ' %')}")
                 for k in pids for c, v in peaks[k].items())
    return _verdict([r for r in rows if r["controller"] in pids], held,
                    "peak error after the first torque: " + measured, key)


def _claim_disturbance_iadrc(ix: _Rows) -> _Checked:
    peaks, rows = _disturbance_peaks(ix)
    if "iadrc" not in peaks or not any(k in peaks for k in _PIDS):
        return _Checked(None, "disturbance scenario not run with the IADRC and a PID")
    lim = CLAIM_LIMITS["disturbance_iadrc_pct"]
    held, parts, cands = True, [], []
    short = _short_labels(peaks["iadrc"])
    for c, v in peaks["iadrc"].items():
        others = [peaks[k].get(c) for k in _PIDS if k in peaks]
        good = v is not None and v < lim and all(o is not None and v < o for o in others)
        held &= good
        parts.append(f"{c} {_fmt(v, ' %')} (PIDs " + ", ".join(_fmt(o, ' %') for o in others)
                     + ")")
        (sev, _), text = _versus(f"{short[c]}: ", v, {k: peaks[k].get(c) for k in _PIDS
                                                      if k in peaks}, " %")
        cands.append(((max(sev, _ratio(v, lim)), 0.0), text))
    return _verdict(rows, held, "IADRC peak error after the first torque: " + "; ".join(parts),
                    _worst(cands))


def _mass_peaks(ix: _Rows) -> tuple[dict[str, float | None], list]:
    rows = ix.of("mass", channel="z")
    return {r["controller"]: r.get("peak_error_pct") for r in rows}, rows


def _claim_mass_error(ix: _Rows) -> _Checked:
    peaks, rows = _mass_peaks(ix)
    if "iadrc" not in peaks:
        return _Checked(None, "mass scenario not run with the IADRC")
    p = peaks["iadrc"]
    held = p is not None and p < CLAIM_LIMITS["mass_error_pct"]
    return _verdict([r for r in rows if r["controller"] == "iadrc"], held,
                    f"IADRC altitude peak error after the mass change: {_fmt(p, ' %')}",
                    f"IADRC {_fmt(p, ' %')}")


def _claim_mass_pid(ix: _Rows) -> _Checked:
    peaks, rows = _mass_peaks(ix)
    pids = [k for k in _PIDS if k in peaks]
    if "iadrc" not in peaks or not pids:
        return _Checked(None, "mass scenario not run with the IADRC and a PID")
    p = peaks["iadrc"]
    held = p is not None and all(q is not None and q > p for q in (peaks[k] for k in pids))
    _, key = _versus("", p, {k: peaks[k] for k in pids}, " %")
    return _verdict(rows, held, "altitude peak error after the mass change: "
                    + ", ".join(f"{k} {_fmt(v, ' %')}" for k, v in peaks.items()), key)


def _claim_decoupling(ix: _Rows) -> _Checked:
    rows = [r for r in ix.of("decoupling") if r["channel"] in ANGLE_CHANNELS]
    worst: dict[str, float | None] = {}
    for k in ("iadrc", *_PIDS):
        mine = [r for r in rows if r["controller"] == k]
        if mine:
            vals = [r["max_coupling"] for r in mine if r.get("max_coupling") is not None]
            worst[k] = max(vals) if vals else None
    pids = [k for k in _PIDS if k in worst]
    if "iadrc" not in worst or not pids:
        return _Checked(None, "decoupling scenario not run with the IADRC and a PID")
    w = worst["iadrc"]
    held = w is not None and w < CLAIM_LIMITS["decoupling_deg"] and all(
        q is not None and q > w for q in (worst[k] for k in pids))
    _, key = _versus("", w, {k: worst[k] for k in pids}, "°")
    return _verdict(rows, held, "largest coupling of a held attitude channel: "
                    + ", ".join(f"{k} {_fmt(v, ' deg')}" for k, v in worst.items()), key)


def _opi_note(others: Mapping[tuple[str, str], Mapping[str, float | None]]) -> str:
    if not others:
        return ""
    return " (not one of the paper's cases, not checked: " + "; ".join(
        f"{s}/{c}: " + ", ".join(f"{k} {_fmt(x)}" for k, x in v.items())
        for (s, c), v in others.items()) + ")"


def _claim_opi(ix: _Rows) -> _Checked:
    cases: dict[tuple[str, str], dict[str, float | None]] = {}
    for r in ix.rows:
        cases.setdefault((r["scenario"], r["case"]), {}).setdefault(r["controller"], r.get("opi"))
    compared = {c: v for c, v in cases.items() if "iadrc" in v and len(v) > 1
                and any(x is not None for x in v.values())}
    checked = {c: v for c, v in compared.items() if c[0] in PAPER_SCENARIOS}
    note = _opi_note({c: v for c, v in compared.items() if c[0] not in PAPER_SCENARIOS})
    if not checked:
        return _Checked(None, "no case of the paper's scenarios with the OPI of the IADRC and "
                        "another controller" + note)
    held, parts, cands = True, [], []
    for (s, c), v in checked.items():
        mine = v["iadrc"]
        good = mine is not None and all(x is not None and mine < x
                                        for k, x in v.items() if k != "iadrc")
        held &= good
        parts.append(f"{s}/{c}: " + ", ".join(f"{k} {_fmt(x)}" for k, x in v.items()))
        cands.append(_versus(f"{s}/{c}: ", mine, {k: x for k, x in v.items() if k != "iadrc"}))
    entered = [r for r in ix.rows if (r["scenario"], r["case"]) in checked]
    got = _verdict(entered, held, "OPI (LPID-normalised): " + "; ".join(parts), _worst(cands))
    return got._replace(measured=got.measured + note)


class _Spec(NamedTuple):
    id: str
    name: str      # short, for a grid's row (CLAIM_LIMITS placeholders)
    claim: str     # as checked (CLAIM_LIMITS placeholders)
    source: str
    check: Callable[[_Rows], _Checked]


_CLAIMS: tuple[_Spec, ...] = (
    _Spec("tracking", "Tracking: settling ≤ {tracking_settling_s:g} s, overshoot ≤ "
          "{tracking_overshoot_pct:g} %",
          "IADRC tracks eq. 29 (2 % settling ≤ {tracking_settling_s:g} s, overshoot ≤ "
          "{tracking_overshoot_pct:g} %)",
          "Sec. 6.1, Figs. 4-7", _claim_tracking),
    _Spec("itae", "Tracking: ITAE below both PIDs",
          "IADRC ITAE lower than both PIDs on each tracked channel",
          "Sec. 6.1, Figs. 4-7", _claim_itae),
    _Spec("disturbance_pid", "Torques: PIDs peak > {disturbance_pid_pct:g} %",
          "PID peaks > {disturbance_pid_pct:g} % under the torques",
          "Sec. 6.2, Figs. 8-10", _claim_disturbance_pid),
    _Spec("disturbance_iadrc", "Torques: IADRC < {disturbance_iadrc_pct:g} %, below PIDs",
          "IADRC peaks < {disturbance_iadrc_pct:g} % and below both PIDs",
          "Sec. 6.2, Figs. 8-10", _claim_disturbance_iadrc),
    _Spec("mass_error", "Mass ×2: altitude error < {mass_error_pct:g} %",
          "Altitude error < {mass_error_pct:g} % after +100 % mass",
          "Sec. 6.3, Fig. 11", _claim_mass_error),
    _Spec("mass_pid", "Mass ×2: PIDs peak higher", "PIDs peak higher after the mass change",
          "Sec. 6.3, Fig. 11", _claim_mass_pid),
    _Spec("decoupling", "Decoupling: IADRC < {decoupling_deg:g}°, PIDs larger",
          "Decoupling: IADRC < {decoupling_deg:g}°, PIDs larger",
          "Sec. 6.4, Fig. 12", _claim_decoupling),
    _Spec("opi", "Lowest OPI in every case", "IADRC lowest OPI in every case",
          "Sec. 6.1-6.4, eq. (28)", _claim_opi),
)


def evaluate_claims(rows: Sequence[Mapping[str, Any]], preset: str) -> list[Claim]:
    """Check the paper's claims against the metric rows of one preset.

    Parameters
    ----------
    rows : sequence of dict
        Metric rows (:func:`metric_rows`); rows of other presets are ignored.
        The claims read the paper's scenarios by name
        (:data:`PAPER_SCENARIOS`: ``tracking``, ``disturbance``, ``mass``,
        ``decoupling``; the OPI claim every case of them, other cases are only
        listed in its ``measured`` text).
    preset : str
        Preset name.

    Returns
    -------
    list of Claim
        In the paper's order. ``held`` is None when the scenario or the
        controllers a claim compares were not run, and False when a run it
        enters stopped; ``key`` is the figure that decides the verdict (the
        run that stopped, if one did; ``"not run"`` when not checked).
    """
    ix = _Rows(rows, preset)
    out = []
    for spec in _CLAIMS:
        held, measured, key = spec.check(ix)
        out.append(Claim(id=spec.id, claim=spec.claim.format(**CLAIM_LIMITS),
                         source=spec.source, preset=preset, measured=measured,
                         held=None if held is None else bool(held), key=key,
                         name=spec.name.format(**CLAIM_LIMITS)))
    return out

