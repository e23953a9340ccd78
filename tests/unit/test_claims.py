"""The claim checks on hand-made metric rows whose verdict is known.

Each claim is fed the rows it reads, built here with the values at, just above
and just below its threshold of ``CLAIM_LIMITS``; with one channel or one
controller wrong while the others are right (so ``all`` cannot become
``any``); with a stopped run it enters (False) or does not enter (no effect);
and without its scenario or controllers (None). Golden verdicts on the shipped
presets are in ``tests/integration/test_claims_golden.py``.
"""

from __future__ import annotations

import pytest

from iadrc.study import CLAIM_LIMITS, ROW_KEYS, evaluate_claims

P = "p"
ANGLES = ("phi", "theta", "psi")
KINDS = ("iadrc", "lpid", "nlpid")
EPS = 1e-9


def row(scenario, case, controller, channel, status="ok", preset=P, **values):
    r = dict.fromkeys(ROW_KEYS)
    r.update(preset=preset, scenario=scenario, case=case, controller=controller,
             channel=channel, status=status, **values)
    return r


def held(rows, cid, preset=P):
    got = {c.id: c for c in evaluate_claims(rows, preset)}[cid]
    assert got.held in (True, False, None)
    return got.held


def measured(rows, cid):
    return {c.id: c for c in evaluate_claims(rows, P)}[cid].measured


def _per(value, ch, default):
    return value.get(ch, default) if isinstance(value, dict) else value


# ---------------------------------------------------------------------------
# tracking and ITAE (scenario "tracking": case ch steps channel ch)
# ---------------------------------------------------------------------------
GOOD_ITAE = {"iadrc": 1.0, "lpid": 2.0, "nlpid": 3.0}


def tracking_rows(ts=1.0, os_=1.0, settled=True, itae=None, status=None):
    """IADRC, LPID and NLPID on four one-channel cases; dict arguments override per channel."""
    itae = itae or GOOD_ITAE
    status = status or {}
    rows = []
    for ch in ("z", *ANGLES):
        for k in KINDS:
            st = status.get((k, ch), "ok")
            ik = itae[k]
            rows.append(row("tracking", ch, k, ch, status=st, n_steps=1,
                            settled=_per(settled, ch, True),
                            settling_s=_per(ts, ch, 1.0), overshoot_pct=_per(os_, ch, 1.0),
                            itae=_per(ik, ch, GOOD_ITAE[k])))
            # a held channel of the case: no steps, never read by the tracking claims
            other = "z" if ch != "z" else "psi"
            rows.append(row("tracking", ch, k, other, status=st, n_steps=0, itae=99.0))
    return rows


def test_tracking_holds_when_every_step_settles_fast_without_overshoot():
    assert held(tracking_rows(), "tracking") is True


def test_tracking_thresholds_are_inclusive():
    lim_t, lim_o = CLAIM_LIMITS["tracking_settling_s"], CLAIM_LIMITS["tracking_overshoot_pct"]
    assert held(tracking_rows(ts=lim_t, os_=lim_o), "tracking") is True  # "<= 3 s, <= 5 %"
    assert held(tracking_rows(ts=lim_t - EPS, os_=lim_o - EPS), "tracking") is True
    assert held(tracking_rows(ts=lim_t + EPS), "tracking") is False
    assert held(tracking_rows(os_=lim_o + EPS), "tracking") is False


@pytest.mark.parametrize("ch", ["z", "theta"])
def test_tracking_fails_on_one_bad_channel(ch):
    assert held(tracking_rows(ts={ch: 3.5}), "tracking") is False
    assert held(tracking_rows(os_={ch: 6.0}), "tracking") is False
    assert held(tracking_rows(ts={ch: None}, settled={ch: False}), "tracking") is False


def test_tracking_needs_the_step_to_have_settled():
    # a settling time with settled False (a step that left the band again) is not enough
    assert held(tracking_rows(settled={"phi": False}), "tracking") is False
    assert held(tracking_rows(os_={"psi": None}), "tracking") is False


def test_tracking_stopped_iadrc_fails_a_stopped_pid_does_not_enter():
    rows = tracking_rows(status={("iadrc", "phi"): "tilt_limit at 3.00 s"})
    assert held(rows, "tracking") is False
    assert "stopped: iadrc tracking/phi (tilt_limit at 3.00 s)" in measured(rows, "tracking")
    rows = tracking_rows(status={("lpid", "phi"): "tilt_limit at 3.00 s"})
    assert held(rows, "tracking") is True
    assert held(rows, "itae") is False  # the ITAE claim compares with the LPID: it enters


def test_tracking_and_itae_not_checked_without_the_scenario():
    rows = [r for r in tracking_rows() if r["controller"] != "iadrc"]
    assert held(rows, "tracking") is None
    assert held(rows, "itae") is None
    assert held([], "tracking") is None


def test_itae_holds_when_the_iadrc_is_below_both_pids_on_every_channel():
    assert held(tracking_rows(), "itae") is True


def test_itae_comparison_is_strict_and_against_both_pids():
    assert held(tracking_rows(itae={"iadrc": 2.0, "lpid": 2.0, "nlpid": 3.0}), "itae") is False
    assert held(tracking_rows(itae={"iadrc": 2.0 - EPS, "lpid": 2.0, "nlpid": 3.0}),
                "itae") is True
    # below the LPID, above the NLPID
    assert held(tracking_rows(itae={"iadrc": 2.5, "lpid": 3.0, "nlpid": 2.0}), "itae") is False
    # above both
    assert held(tracking_rows(itae={"iadrc": 5.0, "lpid": 3.0, "nlpid": 2.0}), "itae") is False


def test_itae_fails_on_one_channel_and_on_a_missing_value():
    bad_phi = {"iadrc": {"phi": 4.0}, "lpid": 2.0, "nlpid": 3.0}
    assert held(tracking_rows(itae=bad_phi), "itae") is False
    none_nlpid = {"iadrc": 1.0, "lpid": 2.0, "nlpid": {"psi": None}}
    assert held(tracking_rows(itae=none_nlpid), "itae") is False


def test_itae_not_checked_without_both_pids():
    rows = [r for r in tracking_rows() if r["controller"] != "nlpid"]
    assert held(rows, "itae") is None
    assert held(rows, "tracking") is True


# ---------------------------------------------------------------------------
# disturbance (scenario "disturbance", one case, peaks in % per angle channel)
# ---------------------------------------------------------------------------
GOOD_DIST = {"iadrc": 10.0, "lpid": 300.0, "nlpid": 250.0}


def disturbance_rows(peaks, status=None):
    """``peaks``: {kind: value or {channel: value}} (other channels: GOOD_DIST); the z rows
    carry a peak that is never read."""
    status = status or {}
    rows = []
    for k, v in peaks.items():
        st = status.get(k, "ok")
        for ch in ("z", *ANGLES):
            pk = 1e6 if ch == "z" else _per(v, ch, GOOD_DIST[k])
            rows.append(row("disturbance", "torques", k, ch, status=st, peak_error_pct=pk))
    return rows


def test_disturbance_claims_hold_on_good_rows():
    rows = disturbance_rows(GOOD_DIST)
    assert held(rows, "disturbance_pid") is True
    assert held(rows, "disturbance_iadrc") is True


def test_pid_peaks_must_exceed_the_threshold_strictly():
    lim = CLAIM_LIMITS["disturbance_pid_pct"]
    at = dict(GOOD_DIST, nlpid={"theta": lim})
    assert held(disturbance_rows(at), "disturbance_pid") is False
    above = dict(GOOD_DIST, nlpid={"theta": lim + EPS})
    assert held(disturbance_rows(above), "disturbance_pid") is True
    below = dict(GOOD_DIST, nlpid={"theta": lim - EPS})
    assert held(disturbance_rows(below), "disturbance_pid") is False


def test_pid_peaks_all_below_fail_and_one_below_fails():
    assert held(disturbance_rows({"iadrc": 10.0, "lpid": 150.0, "nlpid": 120.0}),
                "disturbance_pid") is False
    assert held(disturbance_rows(dict(GOOD_DIST, lpid={"psi": 150.0})),
                "disturbance_pid") is False
    assert held(disturbance_rows(dict(GOOD_DIST, lpid={"psi": None})), "disturbance_pid") is False


def test_pid_claim_reads_only_the_pids():
    # a stopped IADRC does not enter "PID peaks > 200 %"; a stopped PID does
    rows = disturbance_rows(dict(GOOD_DIST, iadrc=None), status={"iadrc": "tilt_limit at 12 s"})
    assert held(rows, "disturbance_pid") is True
    assert held(rows, "disturbance_iadrc") is False
    rows = disturbance_rows(GOOD_DIST, status={"lpid": "tilt_limit at 30.00 s"})
    assert held(rows, "disturbance_pid") is False
    assert held(rows, "disturbance_iadrc") is False  # it compares with the PIDs: it enters
    assert held(disturbance_rows({"iadrc": 10.0}), "disturbance_pid") is None


def test_iadrc_peaks_below_the_threshold_strictly():
    lim = CLAIM_LIMITS["disturbance_iadrc_pct"]
    assert held(disturbance_rows(dict(GOOD_DIST, iadrc={"phi": lim})),
                "disturbance_iadrc") is False
    assert held(disturbance_rows(dict(GOOD_DIST, iadrc={"phi": lim - EPS})),
                "disturbance_iadrc") is True
    assert held(disturbance_rows(dict(GOOD_DIST, iadrc={"phi": lim + EPS})),
                "disturbance_iadrc") is False


def test_iadrc_peaks_must_be_below_each_pid_on_each_channel():
    # below 25 % but above the NLPID's peak on theta
    rows = disturbance_rows({"iadrc": 10.0, "lpid": 300.0, "nlpid": {"theta": 8.0}})
    assert held(rows, "disturbance_iadrc") is False
    rows = disturbance_rows({"iadrc": 10.0, "lpid": 300.0, "nlpid": {"theta": 10.0}})
    assert held(rows, "disturbance_iadrc") is False  # equal is not below
    rows = disturbance_rows(dict(GOOD_DIST, iadrc={"psi": None}))
    assert held(rows, "disturbance_iadrc") is False


def test_iadrc_disturbance_claim_not_checked_without_iadrc_or_pid():
    assert held(disturbance_rows({"iadrc": 10.0}), "disturbance_iadrc") is None
    assert held(disturbance_rows({"lpid": 300.0, "nlpid": 300.0}), "disturbance_iadrc") is None
    # one PID is enough to compare with
    assert held(disturbance_rows({"iadrc": 10.0, "lpid": 300.0}), "disturbance_iadrc") is True


# ---------------------------------------------------------------------------
# mass (scenario "mass", altitude peak error in % of the setpoint)
# ---------------------------------------------------------------------------
def mass_rows(peaks, status=None):
    status = status or {}
    rows = [row("mass", "mass_x2", k, "z", status=status.get(k, "ok"), peak_error_pct=v)
            for k, v in peaks.items()]
    # the attitude rows of the case carry peaks that are never read
    rows += [row("mass", "mass_x2", k, "phi", status=status.get(k, "ok"), peak_error_pct=1e6)
             for k in peaks]
    return rows


@pytest.mark.parametrize(("p", "expected"), [
    (CLAIM_LIMITS["mass_error_pct"], False),          # "< 2 %": exactly 2 fails
    (CLAIM_LIMITS["mass_error_pct"] - EPS, True),
    (CLAIM_LIMITS["mass_error_pct"] + EPS, False),
    (0.0, True),
    (None, False),
])
def test_mass_error_threshold(p, expected):
    assert held(mass_rows({"iadrc": p, "lpid": 14.0, "nlpid": 15.0}), "mass_error") is expected


def test_mass_error_stopped_and_not_run():
    rows = mass_rows({"iadrc": 1.0, "lpid": 14.0}, status={"iadrc": "altitude_bound at 26 s"})
    assert held(rows, "mass_error") is False
    assert held(rows, "mass_pid") is False
    rows = mass_rows({"iadrc": 1.0, "lpid": 14.0}, status={"lpid": "altitude_bound at 26 s"})
    assert held(rows, "mass_error") is True  # the PID's run does not enter the IADRC's claim
    assert held(rows, "mass_pid") is False
    assert held(mass_rows({"lpid": 14.0}), "mass_error") is None


def test_mass_pid_needs_every_pid_strictly_higher():
    assert held(mass_rows({"iadrc": 1.0, "lpid": 14.0, "nlpid": 15.0}), "mass_pid") is True
    assert held(mass_rows({"iadrc": 1.0, "lpid": 1.0, "nlpid": 15.0}), "mass_pid") is False
    assert held(mass_rows({"iadrc": 1.0, "lpid": 1.0 + EPS, "nlpid": 15.0}), "mass_pid") is True
    assert held(mass_rows({"iadrc": 1.0, "lpid": 14.0, "nlpid": 0.5}), "mass_pid") is False
    assert held(mass_rows({"iadrc": 1.0, "lpid": 0.5, "nlpid": 0.7}), "mass_pid") is False
    assert held(mass_rows({"iadrc": None, "lpid": 14.0, "nlpid": 15.0}), "mass_pid") is False
    assert held(mass_rows({"iadrc": 1.0, "lpid": None, "nlpid": 15.0}), "mass_pid") is False
    assert held(mass_rows({"iadrc": 1.0}), "mass_pid") is None


# ---------------------------------------------------------------------------
# decoupling (scenario "decoupling": case ch steps ch, the other angles are held)
# ---------------------------------------------------------------------------
def decoupling_rows(coupling, status=None):
    """``coupling``: {kind: value or {(case, channel): value}} (other held channels: 0.1 deg),
    the held channels' couplings; the stepped channel has none, z is never read."""
    status = status or {}
    rows = []
    for k, v in coupling.items():
        for case in ANGLES:
            st = status.get((k, case), "ok")
            rows.append(row("decoupling", case, k, "z", status=st, max_coupling=1e6))
            for ch in ANGLES:
                c = None if ch == case else _per(v, (case, ch), v if not isinstance(v, dict)
                                                 else 0.1)
                rows.append(row("decoupling", case, k, ch, status=st, max_coupling=c))
    return rows


GOOD_DEC = {"iadrc": 0.5, "lpid": 2.0, "nlpid": 3.0}


def test_decoupling_holds_and_reads_the_worst_held_channel():
    assert held(decoupling_rows(GOOD_DEC), "decoupling") is True
    lim = CLAIM_LIMITS["decoupling_deg"]
    worst_at = dict(GOOD_DEC, iadrc={("psi", "phi"): lim})
    assert held(decoupling_rows(worst_at), "decoupling") is False
    assert held(decoupling_rows(dict(GOOD_DEC, iadrc={("psi", "phi"): lim - EPS})),
                "decoupling") is True
    assert held(decoupling_rows(dict(GOOD_DEC, iadrc={("psi", "phi"): lim + EPS})),
                "decoupling") is False
    assert "iadrc 1 deg" in measured(decoupling_rows(worst_at), "decoupling")


def test_decoupling_pids_must_both_couple_more():
    assert held(decoupling_rows({"iadrc": 0.5, "lpid": 0.4, "nlpid": 3.0}), "decoupling") is False
    assert held(decoupling_rows({"iadrc": 0.5, "lpid": 0.5, "nlpid": 3.0}), "decoupling") is False
    assert held(decoupling_rows({"iadrc": 0.5, "lpid": 0.3, "nlpid": 0.2}), "decoupling") is False
    # the PID's worst channel counts, not its best
    pid_one_bad = {"iadrc": 0.5, "lpid": {("phi", "theta"): 2.0}, "nlpid": 3.0}  # others 0.1
    assert held(decoupling_rows(pid_one_bad), "decoupling") is True


def test_decoupling_stopped_run_fails_and_missing_kinds_are_not_checked():
    rows = decoupling_rows(GOOD_DEC, status={("iadrc", "theta"): "tilt_limit at 9.21 s"})
    assert held(rows, "decoupling") is False
    assert "stopped: iadrc decoupling/theta (tilt_limit at 9.21 s)" in measured(rows, "decoupling")
    rows = decoupling_rows(GOOD_DEC, status={("nlpid", "psi"): "tilt_limit at 9.21 s"})
    assert held(rows, "decoupling") is False
    assert held(decoupling_rows({"iadrc": 0.5}), "decoupling") is None
    assert held(decoupling_rows({"lpid": 2.0, "nlpid": 3.0}), "decoupling") is None


# ---------------------------------------------------------------------------
# OPI (every case of the paper's scenarios; other scenarios listed, not checked)
# ---------------------------------------------------------------------------
OPI_CASES = (("tracking", "z"), ("tracking", "phi"), ("mass", "mass_x2"),
             ("decoupling", "theta"))


def opi_rows(opis, status=None):
    """``opis``: {(scenario, case): {kind: opi}}; each case has a z and a phi row."""
    status = status or {}
    rows = []
    for (s, c), per_kind in opis.items():
        for k, v in per_kind.items():
            st = status.get((s, c, k), "ok")
            rows += [row(s, c, k, ch, status=st, opi=v) for ch in ("z", "phi")]
    return rows


def good_opi():
    return {sc: {"iadrc": 0.4, "lpid": 1.0, "nlpid": 0.9} for sc in OPI_CASES}


def test_opi_holds_when_the_iadrc_is_lowest_in_every_case():
    assert held(opi_rows(good_opi()), "opi") is True


def test_opi_comparison_is_strict_and_against_every_other_kind():
    o = good_opi()
    o[("mass", "mass_x2")]["iadrc"] = 0.9  # equal to the NLPID
    assert held(opi_rows(o), "opi") is False
    o[("mass", "mass_x2")]["iadrc"] = 0.9 - EPS
    assert held(opi_rows(o), "opi") is True
    o[("mass", "mass_x2")]["iadrc"] = 0.95  # below the LPID, above the NLPID
    assert held(opi_rows(o), "opi") is False


def test_opi_fails_in_one_case_or_with_a_missing_value():
    o = good_opi()
    o[("tracking", "phi")]["iadrc"] = 2.0
    assert held(opi_rows(o), "opi") is False
    o = good_opi()
    o[("decoupling", "theta")]["nlpid"] = None
    assert held(opi_rows(o), "opi") is False


def test_opi_of_other_scenarios_is_listed_not_checked():
    o = good_opi()
    o[("trajectory", "helix")] = {"iadrc": 637.0, "lpid": 1.0, "nlpid": 0.94}
    rows = opi_rows(o)
    assert held(rows, "opi") is True
    text = measured(rows, "opi")
    assert "not checked: trajectory/helix: iadrc 637, lpid 1, nlpid 0.94" in text
    # a stopped run there does not enter the claim either
    o[("trajectory", "helix")]["iadrc"] = None
    rows = opi_rows(o, status={("trajectory", "helix", "iadrc"): "tilt_limit at 7.03 s"})
    assert held(rows, "opi") is True


def test_opi_stopped_run_of_a_paper_case_fails():
    o = good_opi()
    o[("decoupling", "theta")]["iadrc"] = None
    rows = opi_rows(o, status={("decoupling", "theta", "iadrc"): "tilt_limit at 9.21 s"})
    assert held(rows, "opi") is False
    o = good_opi()
    rows = opi_rows(o, status={("mass", "mass_x2", "lpid"): "altitude_bound at 30.00 s"})
    assert held(rows, "opi") is False
    assert "stopped: lpid mass/mass_x2 (altitude_bound at 30.00 s)" in measured(rows, "opi")


def test_opi_not_checked_without_a_paper_case():
    assert held(opi_rows({("trajectory", "helix"): {"iadrc": 0.1, "lpid": 1.0}}), "opi") is None
    assert held(opi_rows({("tracking", "z"): {"iadrc": 0.1}}), "opi") is None  # nothing to beat
    assert held(opi_rows({("tracking", "z"): {"iadrc": None, "lpid": None}}), "opi") is None


# ---------------------------------------------------------------------------
# evaluate_claims itself
# ---------------------------------------------------------------------------
def everything():
    """Good rows for every claim; the OPI of every row by its kind (IADRC lowest)."""
    rows = (tracking_rows() + disturbance_rows(GOOD_DIST)
            + mass_rows({"iadrc": 1.0, "lpid": 14.0, "nlpid": 15.0}) + decoupling_rows(GOOD_DEC))
    opis = {"iadrc": 0.4, "lpid": 1.0, "nlpid": 0.9}
    return [dict(r, opi=opis[r["controller"]]) for r in rows]


def test_every_claim_holds_on_good_rows_in_the_papers_order():
    claims = evaluate_claims(everything(), P)
    assert [c.id for c in claims] == ["tracking", "itae", "disturbance_pid", "disturbance_iadrc",
                                      "mass_error", "mass_pid", "decoupling", "opi"]
    assert all(c.held is True for c in claims), [(c.id, c.measured) for c in claims]
    assert all(c.preset == P and c.source and c.claim for c in claims)
    assert "≤ 3 s" in claims[0].claim
    assert "< 2 %" in claims[4].claim


def test_rows_of_other_presets_are_ignored():
    other = [dict(r, preset="q", settling_s=99.0, peak_error_pct=99.0, itae=99.0, opi=99.0,
                  max_coupling=99.0, status="tilt_limit at 1.00 s") for r in everything()]
    assert all(c.held is True for c in evaluate_claims(everything() + other, P))
    assert all(c.held is False for c in evaluate_claims(other, "q"))
    assert all(c.held is None for c in evaluate_claims(everything(), "q"))


def test_a_status_of_none_counts_as_not_stopped():
    rows = [dict(r, status=None) for r in mass_rows({"iadrc": 1.0, "lpid": 14.0})]
    assert held(rows, "mass_error") is True
    assert held(rows, "mass_pid") is True


# ---------------------------------------------------------------------------
# the key figure of each claim (Claim.key) and its short name
# ---------------------------------------------------------------------------
def key(rows, cid):
    return {c.id: c for c in evaluate_claims(rows, P)}[cid].key


def test_tracking_key_is_the_closest_call_when_held_and_the_worst_step_when_not():
    # held: psi's 2.4 s settling is 80 % of the 3 s limit, the largest ratio of all steps
    assert key(tracking_rows(ts={"psi": 2.4}, os_={"z": 3.0}), "tracking") == "psi settling 2.4 s"
    assert key(tracking_rows(ts={"psi": 1.2}, os_={"z": 4.5}), "tracking") == "z overshoot 4.5 %"
    # failed: the overshoot three times its limit beats the settling time just over its own
    rows = tracking_rows(ts={"z": 3.5}, os_={"theta": 15.0})
    assert key(rows, "tracking") == "theta overshoot 15 %"
    # a step that never settled is worse than any figure; among them the larger overshoot
    rows = tracking_rows(ts={"phi": None, "psi": None}, settled={"phi": False, "psi": False},
                         os_={"z": 40.0, "phi": 60.0, "psi": 80.0})
    assert key(rows, "tracking") == "psi not settled, overshoot 80 %"


def test_itae_key_names_the_worst_channel_and_the_best_pid():
    itae = {"iadrc": {"theta": 2.9}, "lpid": 3.0, "nlpid": {"theta": 4.0}}
    assert key(tracking_rows(itae=itae), "itae") == "theta: IADRC 2.9 vs LPID 3"
    itae = {"iadrc": {"phi": 9.0}, "lpid": 2.0, "nlpid": {"phi": 1.5}}
    assert key(tracking_rows(itae=itae), "itae") == "phi: IADRC 9 vs NLPID 1.5"
    itae = {"iadrc": 1.0, "lpid": 2.0, "nlpid": {"psi": None}}
    assert key(tracking_rows(itae=itae), "itae") == "psi: NLPID n/a"


def test_disturbance_keys():
    peaks = {"iadrc": {"theta": 20.0}, "lpid": {"psi": 180.0}, "nlpid": 250.0}
    rows = disturbance_rows(peaks)
    assert key(rows, "disturbance_pid") == "LPID psi 180 %"  # the lowest PID peak decides
    # theta: 20 % is 80 % of the 25 % limit (far below the PIDs): the closest call, shown
    # against the lower PID there (NLPID 250 %, LPID 300 %)
    assert key(rows, "disturbance_iadrc") == "theta: IADRC 20 % vs NLPID 250 %"
    rows = disturbance_rows({"iadrc": {"phi": 5.0}, "lpid": 300.0, "nlpid": {"phi": 6.0}})
    assert key(rows, "disturbance_iadrc") == "phi: IADRC 5 % vs NLPID 6 %"


def test_mass_and_decoupling_keys():
    rows = mass_rows({"iadrc": 1.5, "lpid": 14.0, "nlpid": 6.0})
    assert key(rows, "mass_error") == "IADRC 1.5 %"
    assert key(rows, "mass_pid") == "IADRC 1.5 % vs NLPID 6 %"
    rows = decoupling_rows({"iadrc": {("phi", "psi"): 0.7}, "lpid": 2.0, "nlpid": 3.0})
    assert key(rows, "decoupling") == "IADRC 0.7° vs LPID 2°"


def test_opi_key_is_the_case_where_the_iadrc_comes_closest():
    o = good_opi()
    o[("mass", "mass_x2")] = {"iadrc": 0.8, "lpid": 1.0, "nlpid": 0.85}
    o[("trajectory", "helix")] = {"iadrc": 637.0, "lpid": 1.0}  # not checked: not the key
    assert key(opi_rows(o), "opi") == "mass/mass_x2: IADRC 0.8 vs NLPID 0.85"


def test_a_stopped_run_is_the_key_and_not_run_when_not_checked():
    rows = decoupling_rows(GOOD_DEC, status={("iadrc", "theta"): "tilt_limit at 9.21 s",
                                             ("lpid", "psi"): "tilt_limit at 4.00 s"})
    assert key(rows, "decoupling") == "IADRC stopped (tilt_limit at 9.21 s) +1 more"
    rows = mass_rows({"iadrc": 1.0, "lpid": 14.0}, status={"lpid": "altitude_bound at 26 s"})
    assert key(rows, "mass_pid") == "LPID stopped (altitude_bound at 26 s)"
    assert key(rows, "mass_error") == "IADRC 1 %"  # that run does not enter this claim
    assert all(c.key == "not run" for c in evaluate_claims([], P))


def test_every_key_quotes_numbers_of_its_measured_text_and_every_claim_has_a_short_name():
    import re

    num = r"\d+(?:\.\d+)?(?:e[-+]?\d+)?"
    for rows in (everything(), tracking_rows(ts={"z": 3.5}, os_={"theta": 15.0}),
                 disturbance_rows({"iadrc": {"theta": 20.0}, "lpid": 150.0, "nlpid": 250.0})):
        for c in evaluate_claims(rows, P):
            if c.held is None:
                continue
            assert c.key, c
            assert c.key != "not run", c
            assert set(re.findall(num, c.key)) <= set(re.findall(num, c.measured)), c
    claims = evaluate_claims(everything(), P)
    assert all(c.name and len(c.name) < len(c.claim) + 5 for c in claims)
    assert "≤ 3 s" in claims[0].name
    assert "< 2 %" in claims[4].name
