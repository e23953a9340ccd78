"""The designed presets fly every shipped vehicle under the realistic conditions.

The targets of a 10 deg roll step (overshoot at most 10 %) and a 1 m altitude
step (overshoot at most 5 %), flown by the IADRC of ``iadrc design`` in the
project's simulator (rotor limits, motor lag, onboard sensor noise and delay,
Dryden turbulence, ground): shortened 8 s runs, the step at 1 s. The packaged
``robust`` preset, made for the paper vehicle, limit-cycles on the Hummingbird
(docs/readings.md#control-signal-units); the designed one does not.
"""

from __future__ import annotations

import numpy as np
import pytest

from iadrc.conditions import load_conditions, load_vehicle
from iadrc.design import design
from iadrc.study.run import run_study
from iadrc.study.tasks import task_scenario


@pytest.mark.parametrize("name", ["paper", "hummingbird", "crazyflie", "x500"])
def test_the_designed_iadrc_meets_the_step_targets(name: str) -> None:
    d = design(load_vehicle(name), load_conditions("realistic"), kinds=("iadrc",))
    st = run_study([task_scenario("steps")], [d.preset], ["iadrc"], conditions=["realistic"],
                   vehicle=name)
    res = st.result(next(iter(st.presets)), "steps", "iadrc")
    assert list(res.status) == [0, 0], [res.status_name(i) for i in range(2)]
    after = res.t >= 1.0
    late = res.t >= res.t[-1] - 1.0
    roll = np.degrees(res.states[0, :, 6])
    alt = -res.states[1, :, 2]
    assert np.max(roll[after]) <= 11.0          # overshoot <= 10 % of the 10 deg step
    assert np.max(alt[after]) <= 3.05           # overshoot <= 5 % of the 1 m step
    assert abs(np.mean(roll[late]) - 10.0) < 1.0     # and they get there
    assert abs(np.mean(alt[late]) - 3.0) < 0.15
