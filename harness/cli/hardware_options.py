"""The sensing and actuation options of ``mrise run``, ``mrise ssp`` and ``mrise sweep``.

``--sensor ideal|imu|imu-specific-force`` and the IMU's settings
(mrise_fmu.sensors.ImuParams; mrise_fmu.accelerometer.SpecificForceParams for
imu-specific-force: ``--imu-grade``, ``--k-tilt``, ``--imu-rate``,
``--ang-accel-filter``, ``--imu-seed``),
``--mixer none|x|+``, ``--T-max``, ``--tau-motor`` (mrise_fmu.actuation.RotorParams).
Options not given keep what the system has (the letter's: an ideal sensor, ideal
actuation; a ``--system`` file's: its own sensor and plant parameters), so
``--accel-noise 0.1`` on a file with a sensor changes that one setting. IMU
settings without ``--sensor`` mean ``--sensor imu``.
"""

from __future__ import annotations

import argparse
from dataclasses import fields, replace

from harness.cli.args import non_negative_float, non_negative_int
from harness.cosim import sensor_and_rotors as rig
from harness.cosim.system import System, SystemDescriptionError
from mrise_fmu.accelerometer import GRADES, SpecificForceParams
from mrise_fmu.actuation import MIXERS, RotorParams
from mrise_fmu.errors import ParameterError
from mrise_fmu.sensors import ImuParams

SENSORS = ("ideal", "imu", "imu-specific-force")
SPECIFIC_FORCE_OPTIONS = {"imu_grade": "grade", "imu_rate": "sample_rate",
                          "ang_accel_filter": "ang_accel_tau", "imu_seed": "seed",
                          "k_tilt": "k_tilt"}
MIXER_CHOICES = (rig.IDEAL_ACTUATION, *MIXERS)
# option dest -> ImuParams field
IMU_OPTIONS = {"accel_noise": "accel_noise", "gyro_noise": "gyro_noise",
               "accel_filter": "accel_tau", "ang_accel_filter": "ang_accel_tau",
               "ang_accel": "ang_accel", "imu_rate": "sample_rate", "imu_seed": "seed"}
ROTOR_OPTIONS = {"T_max": "T_max", "tau_motor": "tau_motor"}


def add_options(p: argparse.ArgumentParser) -> None:
    """Add the options; every default is None (= keep the system's)."""
    g = p.add_argument_group(
        "sensing and actuation", "Default: the letter's ideal sensor (the plant's true outputs "
        "feed the controller) and ideal actuation (U1, U2 as commanded). The metrics are "
        "always those of the plant's true states.")
    g.add_argument("--sensor", choices=SENSORS,
                   help="ideal: plant -> controller; imu: plant -> ImuSensor -> controller "
                        "(the Euler signals perturbed); imu-specific-force: an accelerometer "
                        "and gyro with a complementary filter (mrise_fmu.accelerometer)")
    g.add_argument("--imu-grade", dest="imu_grade", choices=sorted(GRADES),
                   help="imu-specific-force: consumer (Bosch BMI088) or tactical "
                        "(ADIS16495) noise and bias (consumer)")
    g.add_argument("--k-tilt", dest="k_tilt", type=non_negative_float,
                   help="imu-specific-force: the complementary filter's crossover [1/s] (1)")
    g.add_argument("--accel-noise", dest="accel_noise", type=non_negative_float,
                   help="accelerometer white noise, std per sample [m/s2] (0)")
    g.add_argument("--gyro-noise", dest="gyro_noise", type=non_negative_float,
                   help="gyro white noise, std per sample [rad/s] (0)")
    g.add_argument("--accel-filter", dest="accel_filter", type=non_negative_float,
                   help="time constant of the accelerometer's first-order filter [s] (0: none)")
    g.add_argument("--ang-accel", dest="ang_accel", choices=("difference", "true"),
                   help="angular acceleration: filtered gyro difference or the plant's "
                        "(difference)")
    g.add_argument("--ang-accel-filter", dest="ang_accel_filter", type=non_negative_float,
                   help="time constant of the gyro difference's filter [s] (0: none)")
    g.add_argument("--imu-rate", dest="imu_rate", type=non_negative_float,
                   help="IMU sample rate [Hz] (0: every communication step)")
    g.add_argument("--imu-seed", dest="imu_seed", type=non_negative_int, help="noise seed (0)")
    g.add_argument("--mixer", choices=MIXER_CHOICES,
                   help="rotor model: none (ideal actuation), x or + (four rotors)")
    g.add_argument("--T-max", dest="T_max", type=non_negative_float,
                   help=f"largest thrust per rotor [N] ({RotorParams.T_max:g}, 2x hover)")
    g.add_argument("--tau-motor", dest="tau_motor", type=non_negative_float,
                   help=f"rotor thrust lag [s] ({RotorParams.tau_motor:g})")


def sensor_from_args(args: argparse.Namespace,
                     base: ImuParams | SpecificForceParams | None
                     ) -> ImuParams | SpecificForceParams | None | bool:
    """The IMU settings asked for: ImuParams, None (ideal), or False (keep `base`'s system)."""
    given = {IMU_OPTIONS[k]: getattr(args, k) for k in IMU_OPTIONS
             if getattr(args, k, None) is not None}
    sensor = getattr(args, "sensor", None)
    specific = {SPECIFIC_FORCE_OPTIONS[k]: getattr(args, k) for k in SPECIFIC_FORCE_OPTIONS
                if getattr(args, k, None) is not None}
    if sensor == "imu-specific-force" or (isinstance(base, SpecificForceParams)
                                          and sensor is None and (given or specific)):
        euler = sorted(set(given) - set(SPECIFIC_FORCE_OPTIONS.values()))
        if euler:
            raise SystemDescriptionError([f"--sensor imu-specific-force has no setting "
                                          f"{_option_of(euler[0])}"])
        start = base if isinstance(base, SpecificForceParams) else SpecificForceParams()
        return _build(SpecificForceParams, start, specific)
    only = sorted(set(specific) - set(given))
    if only:
        raise SystemDescriptionError([f"{_option_of(only[0])} needs --sensor "
                                      "imu-specific-force"])
    if sensor == "ideal":
        if given:
            raise SystemDescriptionError([f"--sensor ideal has no IMU settings (got "
                                          f"{', '.join(sorted(given))})"])
        return None
    if sensor is None and not given:
        return False
    return _build(ImuParams, base if isinstance(base, ImuParams) else ImuParams(), given)


def rotors_from_args(args: argparse.Namespace, base: RotorParams | None
                     ) -> RotorParams | None | bool:
    """The rotor model asked for: RotorParams, None (ideal), or False (keep the system's)."""
    given = {ROTOR_OPTIONS[k]: getattr(args, k) for k in ROTOR_OPTIONS
             if getattr(args, k, None) is not None}
    mixer = getattr(args, "mixer", None)
    if mixer == rig.IDEAL_ACTUATION or (mixer is None and base is None):
        if given:
            raise SystemDescriptionError([f"{', '.join('--' + k.replace('_', '-') for k in given)}"
                                          " needs a rotor model: --mixer x or +"])
        return None if mixer is not None else False
    if mixer is None and not given:
        return False
    if mixer is not None:
        given["mixer"] = mixer
    return _build(RotorParams, base or RotorParams(), given)


def _build(cls: type, base: object, given: dict[str, object]):
    try:
        return replace(base, **given)
    except ParameterError as exc:
        option = _option_of(exc.name)
        raise SystemDescriptionError([f"{option}: {exc.reason}"]) from None


def _option_of(field: str) -> str:
    for table in (SPECIFIC_FORCE_OPTIONS, IMU_OPTIONS, ROTOR_OPTIONS):
        for dest, name in table.items():
            if name == field:
                return "--" + dest.replace("_", "-")
    return field


def apply(system: System, args: argparse.Namespace) -> System:
    """`system` with the sensing and actuation options of `args` applied."""
    sensor = sensor_from_args(args, rig.sensor_of(system))
    if sensor is not False:
        system = rig.with_sensor(system, sensor)
    rotors = rotors_from_args(args, rig.rotors_of(system))
    if rotors is not False:
        system = rig.with_rotors(system, rotors)
    return system


def describe(imu: ImuParams | SpecificForceParams | None, rotors: RotorParams | None) -> str:
    """One line for summaries: what differs from the letter's ideal sensing and actuation."""
    parts = []
    if isinstance(imu, SpecificForceParams):
        parts.append(f"specific-force IMU ({imu.grade}, {imu.sample_rate:g} Hz, "
                     f"k_tilt {imu.k_tilt:g}/s, seed {imu.seed})")
    elif imu is not None:
        default = ImuParams()
        changed = [f"{f.name}={getattr(imu, f.name)}" for f in fields(imu)
                   if getattr(imu, f.name) != getattr(default, f.name)]
        parts.append("IMU" + (f" ({', '.join(changed)})" if changed else ""))
    if rotors is not None:
        parts.append(f"rotors {rotors.mixer}, T_max {rotors.T_max:g} N, "
                     f"tau {rotors.tau_motor:g} s")
    return "; ".join(parts) or "ideal sensor and actuation"
