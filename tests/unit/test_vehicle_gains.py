"""The true input gain of each IADRC unit (docs/readings.md#control-signal-units) on
vehicles other than the paper's, against hand computation from their files' numbers."""

from __future__ import annotations

import pytest

from iadrc.analysis.stability import plant_gain
from iadrc.conditions import load_vehicle

#: Typed from conditions/vehicles/*.toml: (m, Ix, Iy, Iz, b, d, l), and the gains by hand.
HAND = {
    "hummingbird": {"z": 1 / 0.5, "phi": 5.57e-6 * 0.17 / 3.665e-3,
                    "theta": 5.57e-6 * 0.17 / 3.665e-3, "psi": 1.36e-7 / 7.03e-3},
    "crazyflie": {"z": 1 / 0.03, "phi": 2.3e-8 * 0.043 / 1.43e-5,
                  "theta": 2.3e-8 * 0.043 / 1.43e-5, "psi": 7.8e-10 / 2.89e-5},
}


@pytest.mark.parametrize("name", sorted(HAND))
def test_true_gains_follow_the_vehicle(name: str) -> None:
    p = load_vehicle(name).to_params()
    for unit, want in HAND[name].items():
        assert plant_gain(unit, p) == pytest.approx(want, rel=1e-9), unit


def test_the_paper_presets_b0_is_far_from_the_hummingbirds_gain() -> None:
    # the table of docs/readings.md: robust's roll b0 is 15 times the Hummingbird's gain
    from iadrc.presets import load_preset

    b0 = load_preset("robust").iadrc.phi.b0
    assert b0 / HAND["hummingbird"]["phi"] == pytest.approx(15.0, rel=0.01)
    assert 0.5 < b0 / plant_gain("phi", load_vehicle("paper").to_params()) < 2.0
