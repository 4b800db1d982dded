"""The accelerometer study (docs/RESULTS.md, "Attributions"): MRISE, RISE and SE(3)
in the letter's case with the specific-force IMU of ``mrise_fmu.accelerometer`` at consumer
and tactical grade, against the letter's ideal sensing, on the core engine.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

from mrise_fmu.accelerometer import SpecificForceParams
from mrise_fmu.controllers import CONTROLLERS, make_controller
from mrise_fmu.experiment import LETTER, Experiment
from mrise_fmu.metrics import compute_metrics
from mrise_fmu.simulate import simulate

SENSORS = ("ideal", "consumer", "tactical")
# The specific-force IMU without noise or bias: what the estimator itself costs.
NOISELESS = "noiseless"
LAWS = (("mrise", "tuned"), ("rise", "tuned"), ("se3", "tuned"), ("se3", "tuned-pid"))


@dataclass(frozen=True)
class Run:
    law: str
    preset: str
    sensor: str
    seed: int
    step: float

    def scenario(self) -> Experiment:
        gains = CONTROLLERS[self.law].presets[self.preset]
        if self.sensor == "ideal":
            sensor = None
        elif self.sensor == NOISELESS:
            sensor = SpecificForceParams(noise_scale=0.0, seed=self.seed)
        else:
            sensor = SpecificForceParams(self.sensor, seed=self.seed)
        make_controller(self.law, gains)  # refuses a bad preset before a worker starts
        return Experiment(controller=self.law, gains=gains, sensor=sensor, step=self.step,
                        output_every=max(1, round(LETTER.output_interval / self.step)))


def run_one(run: Run) -> dict:
    sc = run.scenario()
    result = simulate(sc)
    row = {"law": run.law, "preset": run.preset, "sensor": run.sensor, "seed": run.seed,
           "step": run.step, "status": result.status, "diverged_at": result.diverged_at}
    if result.status == "ok":
        m = compute_metrics(result.table, sc.t_on, sc.true_plant().m * sc.true_plant().g)
        row.update({f"X{k}": m["rms_after_disturbance"][f"X{k}"] for k in range(1, 5)})
    return row


def runs(seeds: Sequence[int], steps: Sequence[float],
         sensors: Sequence[str] = SENSORS) -> list[Run]:
    """In the order they are worth having: each law with each sensor at the first step and
    the first seed; MRISE and RISE at the other steps (the verdict rule's step check);
    then the other seeds."""
    first = [Run(law, preset, sensor, seeds[0], steps[0])
             for law, preset in LAWS for sensor in sensors]
    finer = [Run(law, "tuned", sensor, seeds[0], step) for step in steps[1:]
             for law in ("mrise", "rise") for sensor in sensors]
    noisy = [s for s in sensors if s not in ("ideal", NOISELESS)]
    more = [Run(law, preset, sensor, seed, steps[0]) for seed in seeds[1:]
            for law, preset in LAWS for sensor in noisy]
    return first + finer + more


def run_all(todo: Sequence[Run], workers: int = 2) -> Iterator[dict]:
    """The rows in the order of ``todo`` as they finish."""
    with ProcessPoolExecutor(workers) as pool:
        yield from pool.map(run_one, todo)


def format_table(rows: Sequence[dict]) -> str:
    """A Markdown table: RMS after t_on per law, preset, sensor, seed and step, and X1
    against the same law's ideal run at the same step."""
    ideal = {(r["law"], r["preset"], r["step"]): r.get("X1") for r in rows
             if r["sensor"] == "ideal"}
    lines = ["| step [ms] | law | preset | sensor | seed | outcome | X1 [m] | X1 / ideal | "
             "X2 [m/s] | X3 [rad] | X4 [rad/s] |",
             "| ---: | --- | --- | --- | ---: | --- | ---: | ---: | ---: | ---: | ---: |"]
    for r in sorted(rows, key=lambda r: (-r["step"], r["law"], r["preset"],
                                         SENSORS.index(r["sensor"]) if r["sensor"] in SENSORS
                                         else len(SENSORS), r["seed"])):
        base = ideal.get((r["law"], r["preset"], r["step"]))
        outcome = r["status"] + (f" at {r['diverged_at']:g} s" if r.get("diverged_at") else "")
        ratio = f"{r['X1'] / base:.4f}" if base and r.get("X1") else "-"
        f = {k: f"{r[k]:.5g}" if r.get(k) is not None else "-" for k in ("X1", "X2", "X3", "X4")}
        lines.append(f"| {r['step'] * 1e3:g} | {r['law']} | {r['preset']} | {r['sensor']} | "
                     f"{r['seed']} | {outcome} | {f['X1']} | {ratio} | {f['X2']} | {f['X3']} | "
                     f"{f['X4']} |")
    return "\n".join(lines)
