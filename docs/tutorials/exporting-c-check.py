"""exporting-c-check.py: the C program's numbers against iadrc's own Python controller.

Usage: python exporting-c-check.py steps.txt (the C program's output), in the folder of
docs/tutorials/exporting-c.sh. It steps iadrc's StepController (the compiled kernels
the simulator runs) through the same inputs as exporting-c-main.c and prints the
largest difference; exit 1 if any number differs by more than 1e-12 (relative).
"""

import sys

import numpy as np

from iadrc.conditions import load_vehicle
from iadrc.control import make_controller
from iadrc.model import wrench_to_rotor_speeds

rows = np.loadtxt(sys.argv[1], ndmin=2)                 # k, wrench (4), omega (4), clipped
ctl = make_controller("iadrc", "designed-x500", T=0.01, vehicle="x500")
plant = load_vehicle("x500").to_params(rotor_limits=True)   # the rotor limits it clips to
deg = np.pi / 180.0
meas = np.zeros(12)
meas[2] = -1.0
ref = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])
ctl.reset(meas, ref)
ref[3] = 10.0 * deg
worst = 0.0
for k, row in enumerate(rows):
    wrench = ctl.step(meas, ref)
    omega, saturated = wrench_to_rotor_speeds(wrench, plant)
    python = np.r_[k, wrench, omega, saturated.sum()]
    worst = max(worst, float(np.max(np.abs(row - python) / np.maximum(np.abs(python), 1e-300))))
    if k in (0, len(rows) - 1):
        print(f"step {k}: C tau_x = {row[2]:.17g} N m, Python {wrench[1]:.17g} N m")
print(f"{len(rows)} steps, largest relative difference C - Python: {worst:.3g}")
sys.exit(0 if worst <= 1e-12 else 1)
