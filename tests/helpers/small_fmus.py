"""Three tiny pythonfmu FMUs for testing the master without the quadrotor.

Their scripts carry unique module names (``mrise_test_*``) because all
pythonfmu FMUs in one process share one interpreter (FMI-NOTES.md).

- TestIntegrator: x' = u + w (explicit Euler, inputs held), continuous output x.
  Fails its step with a "left the domain" message when |x| > limit.
- TestGain: u = -k * x computed at the step start and held (a discrete output,
  like a controller). Raises at t >= fail_at; outputs NaN at t >= nan_at.
- TestSine: y = a*sin(w*t) at the end of each step (continuous), an Integer
  step count, no inputs.
"""

from __future__ import annotations

import io
import zipfile
from pathlib import Path

INTEGRATOR = '''
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status


class TestIntegrator(Fmi2Slave):
    description = "x' = u + w"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.w = 0.0
        self.x = 0.0
        self.x0 = 0.0
        self.limit = 1e300
        self.substeps = 1
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("w", causality=Fmi2Causality.input))
        self.register_variable(Real("x", causality=Fmi2Causality.output))
        for name in ("x0", "limit"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed))
        self.register_variable(Integer("substeps", causality=Fmi2Causality.parameter,
                                       variability=Fmi2Variability.fixed))

    def exit_initialization_mode(self):
        self.x = self.x0

    def do_step(self, current_time, step_size):
        for _ in range(self.substeps):
            self.x += step_size / self.substeps * (self.u + self.w)
        if abs(self.x) > self.limit:
            self.log(f"state left the domain at t = {current_time + step_size}",
                     Fmi2Status.error)
            return False
        return True
'''

GAIN = '''
import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real, String

# pythonfmu 0.7.0 releases the log queue of a slave whose callback raised once
# too often (see fmu_src/mrise_slave_base.py); an extra reference keeps it valid.
_RAISED_LOG_QUEUES = []


class TestGain(Fmi2Slave):
    description = "u = -k x, held over the step"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.x = 0.0
        self.u = 0.0
        self.k = 1.0
        self.fail_at = 1e300
        self.nan_at = 1e300
        self.label = "gain"
        self.register_variable(Real("x", causality=Fmi2Causality.input))
        self.register_variable(Real("u", causality=Fmi2Causality.output,
                                    variability=Fmi2Variability.discrete))
        for name in ("k", "fail_at", "nan_at"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed))
        self.register_variable(String("label", causality=Fmi2Causality.parameter,
                                      variability=Fmi2Variability.fixed))

    def do_step(self, current_time, step_size):
        if current_time >= self.fail_at:
            _RAISED_LOG_QUEUES.append(self.log_queue)
            raise RuntimeError("gain hardware failure")
        self.u = math.nan if current_time >= self.nan_at else -self.k * self.x
        return True
'''

SINE = '''
import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real


class TestSine(Fmi2Slave):
    description = "y = a sin(w t)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.a = 1.0
        self.w = 1.0
        self.y = 0.0
        self.count = 0
        self.register_variable(Real("y", causality=Fmi2Causality.output))
        self.register_variable(Integer("count", causality=Fmi2Causality.output))
        for name in ("a", "w"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.fixed))

    def setup_experiment(self, start_time, stop_time, tolerance):
        self.t0 = start_time

    def exit_initialization_mode(self):
        self.y = self.a * math.sin(self.w * self.t0)

    def do_step(self, current_time, step_size):
        self.y = self.a * math.sin(self.w * (current_time + step_size))
        self.count += 1
        return True
'''

SCRIPTS = {
    "TestIntegrator": ("mrise_test_integrator", INTEGRATOR),
    "TestGain": ("mrise_test_gain", GAIN),
    "TestSine": ("mrise_test_sine", SINE),
}

UNITS = {"TestIntegrator": {"x": "m", "u": "m/s", "w": "m/s"},
         "TestGain": {"x": "m", "u": "m/s"},
         "TestSine": {"y": "m/s"}}


def build_all(directory: Path) -> dict[str, Path]:
    """Build the three FMUs into `directory` and add units to their descriptions."""
    from pythonfmu.builder import FmuBuilder

    paths = {}
    for name, (module, text) in SCRIPTS.items():
        script = directory / f"{module}.py"
        script.write_text(text)
        fmu = Path(FmuBuilder.build_FMU(script, dest=directory))
        set_units(fmu, UNITS[name])
        paths[name] = fmu
    return paths


def set_units(fmu: Path, units: dict[str, str], dest: Path | None = None) -> Path:
    """Rewrite modelDescription.xml with ``unit`` on the given Real variables."""
    import xml.etree.ElementTree as ET

    dest = fmu if dest is None else dest
    with zipfile.ZipFile(fmu) as z:
        members = {n: z.read(n) for n in z.namelist()}
    root = ET.fromstring(members["modelDescription.xml"])
    for sv in root.iter("ScalarVariable"):
        real = sv.find("Real")
        if sv.get("name") in units and real is not None:
            real.set("unit", units[sv.get("name")])
    buf = io.BytesIO()
    ET.ElementTree(root).write(buf, encoding="UTF-8", xml_declaration=True)
    members["modelDescription.xml"] = buf.getvalue()
    with zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as z:
        for n, data in members.items():
            z.writestr(n, data)
    return dest

