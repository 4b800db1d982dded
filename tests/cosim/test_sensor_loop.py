"""Plant with rotors -> ImuSensor -> SE3Controller as FMUs against the core's loop."""

from __future__ import annotations

import numpy as np
import pytest

from harness.cosim.master import Master
from harness.cosim.system import system_from_mapping
from harness.cosim.wiring import resolve
from harness.fmus.cache import ensure_fmus
from mrise_fmu import interface
from mrise_fmu.actuation import RotorParams
from mrise_fmu.experiment import Experiment
from mrise_fmu.sensors import ImuParams
from mrise_fmu.simulate import simulate

pytestmark = pytest.mark.slow  # builds or runs FMUs

STATE = [n for n, _, _ in interface.PLANT_STATE]


def test_fmus_with_imu_rotors_and_se3_are_the_core_loop_bit_for_bit(tmp_path):
    """Plant (rotor model) -> ImuSensor -> SE3Controller as FMUs, by explicit connections,
    against the core's loop with the same options; h = 2^-10 makes t_n + h exact."""
    h, stop = 2.0 ** -10, 0.25  # with rotors the letter's case flips at ~0.5 s
    imu = {"accel_noise": 0.2, "gyro_noise": 0.01, "ang_accel_tau": 0.01, "sample_rate": 512.0,
           "seed": 5}
    rotors = {"mixer": "x", "T_max": 9.81, "tau_motor": 0.02}
    connections = [{"from": f"plant.{n}", "to": f"sensor.{n}_true"} for n in STATE]
    connections += [{"from": f"sensor.{n}", "to": f"controller.{n}"} for n in STATE]
    system = system_from_mapping({
        "experiment": {"start": 0.0, "stop": stop, "step": h},
        "fmu": [{"name": "plant", "source": "QuadrotorPlant",
                 "parameters": {"unc": 0.2, **rotors}},
                {"name": "sensor", "source": "ImuSensor", "parameters": imu},
                {"name": "controller", "source": "SE3Controller"},
                {"name": "reference", "source": "TrajectoryGenerator"},
                {"name": "disturbance", "source": "DisturbanceGenerator",
                 "parameters": {"t_on": 0.125}}],
        "connection": connections}, tmp_path)
    ensure_fmus()
    # The master itself: the plant and the sensor both have outputs x .. psi_ddot, so
    # the table names them plant.x, sensor.x (the harness's metrics expect x).
    master = Master(resolve(system))
    try:
        ours = master.run({}, system.experiment, None)
    finally:
        master.close()
    theirs = simulate(Experiment(controller="se3", stop_time=stop, step=h, t_on=0.125,
                               sensor=ImuParams(**imu), rotors=RotorParams(**rotors)))
    assert ours.status == theirs.status == "ok"
    for name in theirs.table.dtype.names:
        column = f"plant.{name}" if f"plant.{name}" in ours.table.dtype.names else name
        assert np.array_equal(ours.table[column], theirs.table[name]), name
    assert theirs.table["saturated"].any()  # the rotor limits were hit
    assert not np.array_equal(ours.table["sensor.ax"], ours.table["plant.ax"])
