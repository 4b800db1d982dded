"""The page every FMU carries: ``documentation/index.html``, the FMI standard's folder.

Someone handed only an FMU file has its modelDescription.xml (names, units, ranges) and
nothing else. The build (harness/fmus/build.py) writes this page into the archive from
the contract (mrise_fmu.interface) and the registries, so it is never out of date with
the file it is in: what the component is, every port with its unit, range, start value
and allowed strings, how to wire it with the project's other FMUs, its values in the
letter's case, a minimal fmpy example, its limits and platform (the glibc floor of the
binaries it carries: harness/fmus/elf.py), and how to check the file with ``mrise
check``. The page is plain HTML with its style inline: no script, no file or address
outside itself, so any browser (or a tool's viewer) shows it offline.
"""

from __future__ import annotations

import html
import math
from dataclasses import fields

from harness.fmus.model_description import DEFAULT_EXPERIMENT
from harness.fmus.versions import FmiVersion
from mrise_fmu import __version__, interface
from mrise_fmu.controllers import CONTROLLERS
from mrise_fmu.experiment import LETTER
from mrise_fmu.sampling import TOLERANCE

PATH = "documentation/index.html"  # the entry point of FMI 2.0's and FMI 3.0's folder

# What each role's FMU does on a host's step (the sampled-data contract: interface and
# mrise_fmu.sampling), in one paragraph.
ROLE_TEXT = {
    "plant": "A continuous-time model: each doStep(t, h) integrates eq. (1)-(2) from t to "
             "t + h by fixed-step RK4 (<code>substeps</code> steps) with its inputs held at "
             "their values at t; its outputs are the state at t + h and the accelerations "
             "just before it. A host step split in two, or a step that is not exactly the "
             "nominal one, changes the state only by RK4's truncation error (O(h<sup>5</sup>) "
             "per step).",
    "controller": "A sampled-data controller: it samples the plant's outputs and the "
                  "reference at t<sub>n</sub> = t<sub>0</sub> + n T_s of its own time "
                  "(t<sub>0</sub>: its first doStep) and holds its commands in between, "
                  "whatever steps the host takes. A doStep that ends before the next instant "
                  "keeps the outputs; a doStep that holds several instants takes one sample "
                  "at each, with the inputs set at the step's start. An instant within "
                  f"10<sup>{round(math.log10(TOLERANCE))}</sup> T_s of a step's end belongs "
                  "to the next step, so a host's time round-off never adds or drops a "
                  "sample. Set <code>T_s</code> to your communication step.",
    "reference": "A signal source without state: after doStep(t, h) its outputs are the "
                 "reference at t + h.",
    "disturbance": "A signal source without state: after doStep(t, h) its outputs are the "
                   "disturbance at t + h; the plant holds it over its next step.",
    "sensor": "A sampled-data sensor between the plant and a controller: it samples the "
              "plant's true outputs every 1/<code>sample_rate</code> s (every "
              "<code>T_s</code> when <code>sample_rate</code> is 0) of its own time and "
              "holds the measurement in between, whatever steps the host takes (as the "
              "controllers do).",
}

# The letter's case (Section V, Fig. 1-3) as each role's parameters: what
# harness/cosim/systems/letter.toml sets (a test checks the two agree).
LETTER_PARAMETERS = {
    "plant": {"unc": LETTER.unc},
    "reference": {"trajectory": LETTER.trajectory, "speed": LETTER.speed},
    "disturbance": {"kind": LETTER.disturbance, "magnitude": LETTER.magnitude,
                    "t_on": LETTER.t_on},
}

# The capability flags of state save and restore, as each version names them.
STATE_FLAGS = {"2": "canGetAndSetFMUstate, canSerializeFMUstate",
               "3": "canGetAndSetFMUState, canSerializeFMUState"}

STYLE = """
body { font-family: sans-serif; max-width: 70em; margin: 1em auto; padding: 0 1em;
       line-height: 1.4; color: #222; }
table { border-collapse: collapse; margin: 0.5em 0 1em; }
th, td { border: 1px solid #bbb; padding: 0.2em 0.5em; text-align: left;
         vertical-align: top; }
th { background: #eee; }
code, pre { font-family: monospace; background: #f4f4f4; }
pre { padding: 0.5em; overflow-x: auto; }
"""


def _e(value: object) -> str:
    return html.escape(str(value), quote=True)


def _start(port: interface.Port) -> str:
    if port.start is None:
        return ""
    return repr(float(port.start)) if port.type == "Real" else str(port.start)


def _range(port: interface.Port) -> str:
    """A parameter's declared range (the modelDescription's min/max; an open end as such)."""
    if port.type == "String" or port.causality != "parameter":
        return ""
    return str(port.valid)


def ports_section(component: interface.Component) -> str:
    """One table per causality: every port with its type, unit, range, start, strings."""
    out = []
    for causality, title in (("input", "Inputs"), ("output", "Outputs"),
                             ("parameter", "Parameters")):
        ports = component.by_causality(causality)
        if not ports:
            continue
        rows = "\n".join(
            f'<tr id="port-{_e(p.name)}"><td><code>{_e(p.name)}</code></td>'
            f"<td>{_e(p.type)}</td><td>{_e(p.variability)}</td><td>{_e(p.unit)}</td>"
            f"<td>{_e(_range(p))}</td><td>{_e(_start(p))}</td>"
            f"<td>{_e(', '.join(p.allowed))}</td><td>{_e(p.description)}</td></tr>"
            for p in ports)
        out.append(f"<h3>{title} ({len(ports)})</h3>\n<table>\n<tr><th>name</th><th>type</th>"
                   "<th>variability</th><th>unit</th><th>range</th><th>start</th>"
                   f"<th>allowed strings</th><th>description</th></tr>\n{rows}\n</table>")
    return "\n".join(out)


def _fed_by(name: str, fmus: dict[str, interface.Fmu], itself: str) -> list[str]:
    """Which other FMUs' outputs feed the input ``name`` (the IMU's ``<x>_true`` reads the
    plant's ``x``)."""
    wanted = {name, name.removesuffix("_true")}
    return [f"{f.name}.{p.name}" for f in fmus.values() if f.name != itself
            for p in f.component.outputs if p.name in wanted and (
                p.name == name or f.role == "plant")]


def _read_by(name: str, fmus: dict[str, interface.Fmu], itself: str) -> list[str]:
    return [f"{f.name}.{p.name}" for f in fmus.values() if f.name != itself
            for p in f.component.inputs if p.name in (name, f"{name}_true")]


def wiring_section(fmu: interface.Fmu) -> str:
    """Who feeds each input and who reads each output, among the project's FMUs."""
    fmus = interface.fmus()
    rows = []
    for p in fmu.component.inputs:
        rows.append(f"<tr><td>input <code>{_e(p.name)}</code></td>"
                    f"<td>{_e(', '.join(_fed_by(p.name, fmus, fmu.name)) or 'your signal')}"
                    "</td></tr>")
    for p in fmu.component.outputs:
        rows.append(f"<tr><td>output <code>{_e(p.name)}</code></td>"
                    f"<td>{_e(', '.join(_read_by(p.name, fmus, fmu.name)) or '-')}</td></tr>")
    return (
        "<p>Every input takes the output of the same name (the IMU's <code>x_true</code> "
        "... the plant's <code>x</code> ...); nothing has direct feedthrough, so there is no "
        "algebraic loop. The letter's closed loop is QuadrotorPlant, one controller, "
        "TrajectoryGenerator and DisturbanceGenerator (an ImuSensor optionally between "
        "plant and controller). Step them in this order to reproduce the project's numbers "
        "(Gauss-Seidel): ImuSensor, the controller, QuadrotorPlant, then the two "
        "generators: a discrete output (controller, IMU) is held from its step's start, so "
        "its reader steps after it; a continuous output is the value at the end of the last "
        "step, so its reader steps before it. Stepping every FMU in parallel (Jacobi) adds "
        "one step of delay on every connection.</p>\n"
        "<table>\n<tr><th>port</th><th>connected to</th></tr>\n" + "\n".join(rows)
        + "\n</table>")


def _value(v: object) -> str:
    return repr(float(v)) if isinstance(v, float) else str(v)


def letter_section(fmu: interface.Fmu) -> str:
    """This FMU's parameter values in the letter's case, and the letter's experiment."""
    step = DEFAULT_EXPERIMENT["stepSize"]
    experiment = (f"<p>The letter's experiment: from t = {LETTER.start_time:g} s to "
                  f"{LETTER.stop_time:g} s at a communication step of {step:g} s (its "
                  "DefaultExperiment), every RMS figure of the letter's case within 1 % of "
                  "its h &rarr; 0 limit there.</p>")
    if fmu.role == "controller":
        presets = CONTROLLERS[fmu.law].presets
        names = list(presets)
        gains = [f.name for f in fields(next(iter(presets.values())))]
        rows = "\n".join(f"<tr><td><code>{_e(g)}</code></td>" + "".join(
            f"<td>{_e(_value(getattr(presets[n], g)))}</td>" for n in names) + "</tr>"
            for g in gains)
        return (f"{experiment}\n<p>The gains of its presets (the start values are "
                "<code>tuned</code>; <code>paper</code> is Section V's published set where "
                "the law has one):</p>\n<table>\n<tr><th>gain</th>"
                + "".join(f"<th>{_e(n)}</th>" for n in names) + f"</tr>\n{rows}\n</table>"
                f"\n<p><code>T_s</code> = {step:g} s in the letter's case.</p>")
    if fmu.role == "sensor":
        return (f"{experiment}\n<p>The letter's controllers read the plant's true outputs: "
                "its case has no sensor. This IMU is the project's, for studies beyond the "
                "letter.</p>")
    values = LETTER_PARAMETERS.get(fmu.role, {})
    rows = "\n".join(f"<tr><td><code>{_e(k)}</code></td><td>{_e(_value(v))}</td>"
                     f"<td>{_e(_start(fmu.component.port(k)))}</td></tr>"
                     for k, v in values.items())
    return (f"{experiment}\n<table>\n<tr><th>parameter</th><th>the letter's case</th>"
            f"<th>start value</th></tr>\n{rows}\n</table>")


# A minimal example per role: the inputs it sets (beyond zeros), the parameters, what it
# prints. The file name is the FMU's; the test runs each with fmpy alone.
EXAMPLES = {
    "plant": ({"U1": 21.62}, {"unc": 0.0}, ["z", "vz"],
              "2 N above hover (m g = 19.62 N) for 1 s: z climbs about 0.5 m"),
    "controller": ({"xd": 1.0, "zd": 0.5}, {"T_s": 0.00025}, ["U1", "u1_x", "u1_z"],
                   "the reference 1 m ahead and 0.5 m up, no plant to follow it (open loop): "
                   "the commands grow with the error's integral"),
    "reference": ({}, {"trajectory": "helix"}, ["xd", "yd", "zd"],
                  "the helix of eq. (46)"),
    "disturbance": ({}, {"t_on": 0.5}, ["d_x", "d_phi"],
                    "Section V's sinusoid, switched on at 0.5 s"),
    "sensor": ({"z_true": 1.0}, {"T_s": 0.00025}, ["z", "ax"],
               "the true z = 1 m measured, sampled every T_s"),
}


def example(fmu: interface.Fmu) -> str:
    """A script that runs this FMU alone with fmpy's simulate_fmu and prints its outputs."""
    inputs, start_values, outputs, what = EXAMPLES[fmu.role]
    has_inputs = bool(fmu.component.inputs)
    lines = (["import numpy as np", "from fmpy import read_model_description, simulate_fmu"]
             if has_inputs else ["from fmpy import simulate_fmu"])
    lines += ["", f'FMU = "{fmu.name}.fmu"  # this file']
    if has_inputs:
        lines += ["# Every input in the table (fmpy warns about any it lacks); 0 unless set.",
                  "names = [v.name for v in read_model_description(FMU).modelVariables",
                  '         if v.causality == "input"]',
                  'inputs = np.zeros(2, dtype=[("time", float)] + [(n, float) for n in names])',
                  'inputs["time"] = (0.0, 1.0)',
                  *(f'inputs["{k}"] = {v!r}' for k, v in inputs.items())]
    lines += [f"# {what}",
              "result = simulate_fmu(FMU, stop_time=1.0,",
              "                      output_interval=0.00025,  # the communication step",
              f"                      start_values={start_values!r},",
              *(["                      input=inputs,"] if has_inputs else []),
              f"                      output={outputs!r})",
              "for name in result.dtype.names[1:]:",
              '    print(name, f"{result[name][-1]:.6g}")']
    return "\n".join(lines) + "\n"


def limits_section(fmu: interface.Fmu, fmi: FmiVersion, floor: dict[str, str],
                   runtime: str) -> str:
    floor_text = ", ".join(f"{k} {v}" for k, v in sorted(floor.items())) or "unknown"
    items = [
        f"FMI {fmi.fmi} Co-Simulation only (no Model Exchange).",
        f"Linux x86-64 only; the binaries need at least: {floor_text} (glibc's and "
        "libstdc++'s symbol versions).",
        f"{runtime}. In a Python host (fmpy, libcosimpy) it runs on the host's Python "
        "instead, on its standard library alone: nothing needs to be installed, no "
        "particular Python version, no numpy.",
        f"Every parameter is fixed: set it before fmi{fmi.name}ExitInitializationMode. A "
        "value outside its range, or a String it does not "
        "list, is refused at the set call (Error, logged with the parameter's name and "
        "rule, nothing set); a later set of a parameter is refused the same way.",
        "A non-finite input refuses the doStep that would use it (Discard, logged with the "
        "input's name; the same step goes through with valid inputs); one set before "
        f"fmi{fmi.name}ExitInitializationMode refuses the initialisation (Error, logged with "
        "its name). No call answers a non-finite output: outputs that would not be finite "
        "(huge inputs) are refused the same way, a step's stopping the FMU (Discard).",
        "Variable communication steps are accepted (canHandleVariableCommunicationStepSize)"
        "; a doStep must start where the last one ended (to 1e-9 relative round-off).",
        "State save and restore, and serialised states, are supported "
        f"({STATE_FLAGS[fmi.name]}).",
    ]
    if fmu.role == "plant":
        items.append("The plant refuses to leave the model's domain: roll or pitch at "
                     "&plusmn;&pi;/2, or a non-finite state, gives Discard for that and every "
                     "later step.")
    return "<ul>\n" + "\n".join(f"<li>{item}</li>" for item in items) + "\n</ul>"


def check_section(fmu: interface.Fmu) -> str:
    return (
        "<p>Everything below needs only this file (and, for <code>mrise check</code>, the "
        "project's package installed from its wheel: <code>pip install "
        f"mrise_fmu-{_e(__version__)}-py3-none-any.whl</code>; no source checkout):</p>\n"
        "<table>\n<tr><th>command</th><th>what it checks</th></tr>\n"
        f"<tr><td><code>mrise check {_e(fmu.name)}.fmu</code></td><td>the project's contract "
        "checks: the description validates, the ports are this page's, the FMI state "
        "machine's refusals, bad host calls, state save and restore, a run equal to the "
        "core's bit for bit, a C host's robustness cases (needs a C compiler); a table, "
        "exit 0 when all pass</td></tr>\n"
        f"<tr><td><code>fmpy validate {_e(fmu.name)}.fmu</code></td><td>fmpy's checks of "
        "the model description</td></tr>\n"
        f"<tr><td><code>fmpy info {_e(fmu.name)}.fmu</code></td><td>the variables and "
        "capabilities as fmpy reads them</td></tr>\n</table>")


def index_html(name: str, fmi: FmiVersion, floor: dict[str, str], runtime: str) -> str:
    """The page of FMU ``name`` of version ``fmi``; ``floor``: its binaries' symbol-version
    floor, ``runtime``: the sentence saying what Python it runs on outside a Python host."""
    fmu = interface.fmus()[name]
    component = fmu.component
    sections = [
        ("What it is", f"<p>{_e(component.description)}. One component of mrise-fmu "
         f"{_e(__version__)}, the quadrotor controller of the letter <em>Robust Nonlinear "
         "Control-Based Trajectory Tracking for Quadrotors Under Uncertainty</em> (a "
         "modified RISE, MRISE, law) with its plant, baselines and signals, each an FMU.</p>"
         f"\n<p>{ROLE_TEXT[fmu.role]}</p>"),
        ("Ports", ports_section(component)),
        ("How to wire it", wiring_section(fmu)),
        ("The letter's case", letter_section(fmu)),
        ("A minimal fmpy example", "<p>With fmpy alone (<code>pip install fmpy</code>), in "
         "the folder of this file:</p>\n<pre><code class=\"language-python\">"
         f"{_e(example(fmu))}</code></pre>"),
        ("Limits and platform", limits_section(fmu, fmi, floor, runtime)),
        ("Checking the file", check_section(fmu)),
    ]
    toc = "".join(f'<li><a href="#s{k}">{title}</a></li>' for k, (title, _) in
                  enumerate(sections))
    body = "\n".join(f'<h2 id="s{k}">{title}</h2>\n{text}' for k, (title, text) in
                     enumerate(sections))
    return (f'<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
            f"<title>{_e(name)} (FMI {fmi.fmi})</title>\n<style>{STYLE}</style>\n</head>\n"
            f"<body>\n<h1>{_e(name)} <small>FMI {fmi.fmi} Co-Simulation</small></h1>\n"
            f"<ul>{toc}</ul>\n{body}\n</body>\n</html>\n")


