"""mrise_fmu: the MRISE letter's quadrotor plant and control laws in plain Python.

Modules, one job each:

- ``interface``: ports of every component (the FMU contract);
- ``params``: Table I and the uncertainty model;
- ``dynamics``: eq. (1)-(2), RK4;
- ``actuation``: optional rotor-level actuation (mixer, thrust limits, motor lag);
- ``sensors``: the IMU model between plant and controller;
- ``references``, ``disturbances``: the letter's signals and others;
- ``controllers``: MRISE (eq. 16, 31), RISE baseline, SE(3) geometric control, desired
  attitude (19)-(21), gains;
- ``analysis``: linearised poles and the gain conditions (33)-(35);
- ``metrics``: tracking errors and RMS of X1..X4;
- ``simulate``: the in-process closed loop (the co-simulation's reference).
"""

__version__ = "0.1.0"
