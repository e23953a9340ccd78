"""The controller's initial state (quad_reset, one kernel for init_state and the C reset)."""

import numpy as np

from iadrc.control import init_state
from iadrc.control import layout as L


def test_init_state_is_the_documented_start_of_every_block():
    rng = np.random.default_rng(5)
    x0, ref0 = rng.normal(size=(3, 12)), rng.normal(size=(3, 6))
    got = init_state(x0, ref0)
    assert got.shape == (3, L.N_STATE)
    # by hand: the outputs (altitude = -z NED, phi, theta, psi, x, y) and their references
    ys = np.stack([-x0[:, 2], x0[:, 6], x0[:, 7], x0[:, 8], x0[:, 0], x0[:, 1]], axis=1)
    rs = np.stack([ref0[:, 2], ref0[:, 3], ref0[:, 4], ref0[:, 5], ref0[:, 0], ref0[:, 1]],
                  axis=1)
    expect = np.zeros((3, L.N_STATE))
    for b in range(6):
        o = b * L.STATE_STRIDE
        expect[:, o + 0] = rs[:, b]                  # ITD r1 = r(0), r2 = 0
        expect[:, o + 2] = ys[:, b]                  # observer [y(0), 0, 0]
        expect[:, o + 5] = ys[:, b]                  # previous y
        expect[:, o + 7] = rs[:, b] - ys[:, b]       # previous error; integral 0
    np.testing.assert_array_equal(got, expect)
    # one row broadcast against many
    np.testing.assert_array_equal(init_state(x0[0], ref0), init_state(np.tile(x0[0], (3, 1)),
                                                                      ref0))
