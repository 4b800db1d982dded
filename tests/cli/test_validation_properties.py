"""Generated flag values and system files thrown at the validation layer (issue 19, item 7).

Whatever the input, a command either accepts it (it reaches the work, which is replaced here
by a stand-in that says so) or refuses it: exit 2, one line ``mrise CMD: error: ...``, no
traceback, nothing written. Hypothesis draws a bounded number of examples, each with a
deadline that stands for "no hang".
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import os
import tempfile
import unicodedata
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from harness.cli import build_parser, main, ranges
from harness.cosim.experiment import LETTER_SYSTEM
from tests.helpers.work_stand_in import replace_work

LETTER_TOML = LETTER_SYSTEM.read_text()
SETTINGS = settings(max_examples=60, deadline=10_000, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow,
                                           HealthCheck.function_scoped_fixture])


class WorkReachedError(Exception):
    """The input got past every check: the work would start here."""


def _accept(*_a, **_k):
    raise WorkReachedError


@contextlib.contextmanager
def stand_in_for_work():
    with pytest.MonkeyPatch.context() as mp:
        replace_work(mp.setattr, _accept)
        yield


def _files(folder: Path) -> dict[str, tuple[int, int] | None]:
    return {str(p.relative_to(folder)): None if p.is_dir() else (p.stat().st_size,
                                                                 p.stat().st_mtime_ns)
            for p in folder.rglob("*")}


def check(argv: list[str], folder: Path) -> None:
    """Run `argv` in `folder`: accepted, or refused in one line with nothing written."""
    before = _files(folder)
    err, out = io.StringIO(), io.StringIO()
    cwd = os.getcwd()
    os.chdir(folder)
    try:
        with stand_in_for_work(), contextlib.redirect_stderr(err), \
                contextlib.redirect_stdout(out):
            try:
                code = main(argv)
            except WorkReachedError:
                return
            except SystemExit as exc:
                code = exc.code
    finally:
        os.chdir(cwd)
    text = err.getvalue()
    assert "Traceback" not in text + out.getvalue(), (argv, text)
    if code == 0:  # e.g. a command that needs no work for this input
        return
    assert code == 2, (argv, code, text)
    assert text.strip().splitlines()[-1].startswith("mrise "), (argv, text)
    assert _files(folder) == before, argv


# --- flag values ---------------------------------------------------------------------------

TEXT = st.text(st.characters(blacklist_categories=("Cs", "Cc")), max_size=8)
NUMBER_TEXT = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-(2**70), 2**70).map(str),
    st.sampled_from(["", " ", "abc", "1e308", "-1e308", "1e-320", "-0", "0x10", "1_000",
                     " 1 ", "true", "nan", "inf", "2147483648", "4294967296", "1.5"]),
    TEXT)
LIST_TEXT = st.one_of(
    st.lists(NUMBER_TEXT, max_size=4).map(",".join),
    st.tuples(NUMBER_TEXT, NUMBER_TEXT, NUMBER_TEXT).map(":".join),
    st.sampled_from(["0:0.3:1e-300", "1,1", "0:1e12:1", "mrise,mrise", "mrise,rise,se3",
                     "rise", "lqr", ","]))
RUN_FLAGS = {
    "--unc": NUMBER_TEXT, "--magnitude": NUMBER_TEXT, "--t-on": NUMBER_TEXT,
    "--speed": NUMBER_TEXT, "--stop-time": NUMBER_TEXT, "--step": NUMBER_TEXT,
    "--output-interval": NUMBER_TEXT, "--seed": NUMBER_TEXT, "--imu-seed": NUMBER_TEXT,
    "--accel-noise": NUMBER_TEXT, "--T-max": NUMBER_TEXT, "--tau-motor": NUMBER_TEXT,
    "--controller": st.sampled_from(["mrise", "rise", "se3", "lqr", ""]),
    "--compare": LIST_TEXT, "--engine": st.sampled_from(["fmu", "core", "compiled", "gpu"]),
    "--sensor": st.sampled_from(["ideal", "imu", "gps"]),
    "--mixer": st.sampled_from(["none", "x", "+", "h"]),
    "--uncertainty": st.sampled_from(["letter", "independent", "gaussian"]),
    "--out": st.one_of(st.just(""), st.just("o"), st.just("a" * 300), st.just("o/x")),
}
SWEEP_FLAGS = {
    "--controllers": LIST_TEXT, "--unc": LIST_TEXT, "--magnitude": LIST_TEXT,
    "--stop-time": NUMBER_TEXT, "--step": NUMBER_TEXT, "--output-interval": NUMBER_TEXT,
    "--monte-carlo": NUMBER_TEXT, "--seed": NUMBER_TEXT, "--workers": NUMBER_TEXT,
    "--t-on": NUMBER_TEXT, "--speed": NUMBER_TEXT, "--verify": NUMBER_TEXT,
    "--engine": st.sampled_from(["fmu", "core", "compiled"]),
    "--uncertainty": st.sampled_from(["letter", "independent"]),
    "--imu-seed": NUMBER_TEXT, "--sensor": st.sampled_from(["ideal", "imu"]),
}


def flags(table: dict) -> st.SearchStrategy[list[str]]:
    chosen = st.lists(st.sampled_from(sorted(table)), min_size=1, max_size=4, unique=True)
    return chosen.flatmap(lambda names: st.tuples(*(table[n] for n in names)).map(
        lambda values: [f"{n}={v}" for n, v in zip(names, values)]))


@SETTINGS
@given(argv=flags(RUN_FLAGS))
def test_generated_run_options(argv):
    with tempfile.TemporaryDirectory() as tmp:
        has_out = any(a.startswith("--out=") for a in argv)
        check(["run", "--no-progress", *argv, *([] if has_out else ["--out", "o"])],
              Path(tmp))


@SETTINGS
@given(argv=flags(SWEEP_FLAGS))
def test_generated_sweep_options(argv):
    with tempfile.TemporaryDirectory() as tmp:
        check(["sweep", "--no-progress", "--out", "sw", *argv], Path(tmp))


@SETTINGS
@given(argv=flags({"--repeats": NUMBER_TEXT, "--stop-time": NUMBER_TEXT,
                   "--step": NUMBER_TEXT, "--sweep-runs": NUMBER_TEXT,
                   "--sweep-stop-time": NUMBER_TEXT, "--workers": NUMBER_TEXT}))
def test_generated_bench_options(argv):
    with tempfile.TemporaryDirectory() as tmp:
        check(["bench", *argv], Path(tmp))


# --- system files --------------------------------------------------------------------------


def toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf") \
            if math.isinf(value) else repr(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(map(toml_value, value)) + "]"
    return "{ " + ", ".join(f"k{n} = {toml_value(v)}" for n, v in enumerate(value.values())) \
        + " }"


SCALARS = st.one_of(st.booleans(), st.floats(), st.integers(-(2**66), 2**66),
                    st.text(st.characters(blacklist_categories=("Cs", "Cc")), max_size=6))
VALUES = st.one_of(SCALARS, st.lists(SCALARS, max_size=3),
                   st.dictionaries(st.sampled_from("ab"), SCALARS, max_size=2))
KEYS = {
    "[experiment]": ["start", "stop", "step", "output_interval", "algorithm",
                     "connections_start", "order", "seed"],
    "unc = 0.2": ["unc", "m", "g", "substeps", "mixer", "T_max", "k_x", "wobble"],
    "speed = 1.0": ["speed", "radius", "trajectory"],
    "t_on = 25.0": ["t_on", "magnitude", "kind"],
}


@st.composite
def system_files(draw) -> str:
    text = LETTER_TOML
    for _ in range(draw(st.integers(1, 3))):
        anchor = draw(st.sampled_from(sorted(KEYS)))
        key, value = draw(st.sampled_from(KEYS[anchor])), toml_value(draw(VALUES))
        if anchor == "[experiment]":
            text = text.replace(anchor, f"{anchor}\n{key} = {value}", 1)
        else:
            text = text.replace(anchor, f"{anchor}, {key} = {value}", 1)
    return text


@SETTINGS
@given(text=system_files())
def test_generated_system_files(text):
    with tempfile.TemporaryDirectory() as tmp:
        Path(tmp, "s.toml").write_text(text)
        check(["run", "--no-progress", "--system", "s.toml", "--out", "o"], Path(tmp))


# --- the whole command line, drawn from the parser itself (issue 26, item 6) ---------------

def _commands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


COMMANDS = _commands()
# Path texts a user (or a file name) may bring: control characters, escape codes, bidi
# overrides, over-long parts and paths, parent references.
PATH_TEXT = st.one_of(
    st.sampled_from(["", "o", "o/x", "../o", "a" * 300, "/".join(["d"] * 300),
                     "e\x1b[31mscape", "line\nbreak", "bi\u202edi", "tab\tx", "nul\x00x"]),
    st.text(st.characters(blacklist_categories=("Cs",)), min_size=1, max_size=12))


def _value_strategy(action: argparse.Action) -> st.SearchStrategy[str]:
    """Text for the value of `action`: numbers, their range's edges, choices and junk."""
    option = max(action.option_strings, key=len)
    if action.choices is not None:
        return st.one_of(st.sampled_from([str(c) for c in action.choices]), TEXT)
    if ranges.numeric(action):
        edges = []
        allowed = ranges.RANGES.get(option)
        if allowed is not None and math.isfinite(allowed.high):
            edges = [repr(allowed.high), repr(allowed.high * 1.5), repr(allowed.low)]
        return st.one_of(NUMBER_TEXT, LIST_TEXT, st.sampled_from(edges or ["1"]))
    if getattr(action.type, "__name__", "") == "path":
        return PATH_TEXT
    return st.one_of(TEXT, LIST_TEXT, PATH_TEXT)


def _argv(command: str) -> st.SearchStrategy[list[str]]:
    parser = COMMANDS[command]
    table = {max(a.option_strings, key=len): a for a in parser._actions
             if a.option_strings and a.nargs != 0 and not isinstance(a, argparse._HelpAction)}
    flags_ = {name: _value_strategy(action) for name, action in table.items()}
    switches = [max(a.option_strings, key=len) for a in parser._actions
                if a.option_strings and a.nargs == 0 and not isinstance(a, argparse._HelpAction)]
    return st.tuples(flags(flags_) if flags_ else st.just([]),
                     st.lists(st.sampled_from(switches or ["--help"]), max_size=1,
                              unique=True) if switches else st.just([]))\
        .map(lambda p: [*p[0], *p[1]])


# Commands whose positional arguments the generator must give (a file, a folder).
POSITIONAL = {"check": ["none.fmu"], "report": ["sw"]}
NEEDS_OUT = {"sweep", "ssp"}


@pytest.mark.parametrize("command", sorted(set(COMMANDS) - {"demo"}))
def test_generated_options_of_every_command(command):
    """Any options of any command, their values drawn from the parser: accepted (the work
    stood in) or refused in one line, exit 2, nothing written, no raw control character."""

    @SETTINGS
    @given(argv=_argv(command))
    def one(argv):
        with tempfile.TemporaryDirectory() as tmp:
            has_out = any(a.startswith("--out=") for a in argv)
            out = [] if has_out or command not in NEEDS_OUT else ["--out", "o"]
            err = io.StringIO()
            with contextlib.redirect_stderr(err):
                check([command, *POSITIONAL.get(command, []), *argv, *out], Path(tmp))
            unshown = [c for c in err.getvalue() if c != "\n" and not c.isprintable()
                       and unicodedata.category(c) in ("Cc", "Cf")]
            assert not unshown, (argv, err.getvalue())

    one()


def test_every_number_of_every_command_has_a_range():
    """The range table covers every numeric option (the generator above draws its edges),
    each default is inside it, and an option shared by commands has one range."""
    for command, parser in COMMANDS.items():
        for action in parser._actions:
            if action.option_strings and ranges.numeric(action):
                option = max(action.option_strings, key=len)
                assert option in ranges.RANGES, f"mrise {command} {option} has no range"
                allowed = ranges.RANGES[option]
                for value in (action.default if isinstance(action.default, (list, tuple))
                              else [action.default]):
                    assert value is None or not allowed.exceeds(value), (command, option)


# Values at the top and bottom of the sensing and actuation ranges, run for real on the core
# engine (a hundredth of a second of simulated time): diverged or ok, never a traceback.
HARDWARE = ["--accel-noise", "--gyro-noise", "--accel-filter", "--ang-accel-filter",
            "--imu-rate", "--k-tilt", "--T-max", "--tau-motor", "--magnitude", "--speed",
            "--omega-f"]


# The figures of each run cost about 3 s of CPU (matplotlib's layout and rendering), so the
# fast tier runs the generated cases without them, and `make test` draws the figures of the
# first 8 of the same cases (derandomized: the same sequence), which reach every edge, so a
# traceback in the figures of an extreme run is found by the full suite.
EDGE_CASES = dict(chosen=st.lists(st.sampled_from(HARDWARE), min_size=1, max_size=3,
                                  unique=True),
                  edge=st.sampled_from(["high", "low", "tiny"]))
CASE_SETTINGS = dict(deadline=None, derandomize=True,
                     suppress_health_check=[HealthCheck.too_slow])


@settings(max_examples=25, **CASE_SETTINGS)
@given(**EDGE_CASES)
def test_numbers_inside_their_ranges_run_without_a_traceback(chosen, edge):
    _run_at_the_edge(chosen, edge, figures=False)


@pytest.mark.slow
@settings(max_examples=8, **CASE_SETTINGS)
@given(**EDGE_CASES)
def test_numbers_inside_their_ranges_draw_their_figures_without_a_traceback(chosen, edge):
    _run_at_the_edge(chosen, edge, figures=True)


def _run_at_the_edge(chosen: list[str], edge: str, figures: bool) -> None:
    argv = ["run", "--engine", "core", "--stop-time", "0.02", "--output-interval", "0.01",
            "--t-on", "0", "--no-progress"]
    for option in chosen:
        allowed = ranges.RANGES[option]
        value = {"high": allowed.high, "low": allowed.low if not allowed.low_open else
                 allowed.high * 1e-12, "tiny": max(allowed.low, 1e-300) if not
                 allowed.low_open else 1e-300}[edge]
        argv += [option, repr(value)]
    if any(o in chosen for o in ("--T-max", "--tau-motor")):
        argv += ["--mixer", "x"]
    if any(o in chosen for o in ("--k-tilt",)):
        argv += ["--sensor", "imu-specific-force"]
        argv = [a for i, a in enumerate(argv) if not (
            a in ("--accel-noise", "--gyro-noise", "--accel-filter") or
            (i > 0 and argv[i - 1] in ("--accel-noise", "--gyro-noise", "--accel-filter")))]
    import harness.cli.run as run_command

    no_figures = contextlib.nullcontext() if figures else pytest.MonkeyPatch.context()
    with tempfile.TemporaryDirectory() as tmp, no_figures as patch:
        if patch is not None:
            patch.setattr(run_command, "write_figures", lambda *args, **kwargs: [])
        err, out = io.StringIO(), io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            try:
                code = main([*argv, "--out", str(Path(tmp) / "o")])
            except SystemExit as exc:
                code = exc.code
        text = err.getvalue() + out.getvalue()
        assert "Traceback" not in text and "math domain error" not in text, (argv, text)
        assert code in (0, 1, 2), (argv, code, text)


def test_the_ranges_are_the_documented_ones():
    """docs/RELIABILITY.md's table of ranges is harness.cli.ranges.RANGES, row for row."""
    text = (Path(__file__).resolve().parents[2] / "docs" / "RELIABILITY.md").read_text()
    rows = [f"| `{option}` | {allowed} |" for option, allowed in ranges.RANGES.items()]
    assert "\n".join(rows) in text
