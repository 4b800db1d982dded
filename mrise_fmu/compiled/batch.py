"""The batch engine: many draws in lock-step, the loop over draws vectorised.

``simulate_lockstep(scenarios)`` returns what ``compiled.simulate_batch`` returns (per run:
status, time of divergence, final state, the metrics of ``compute_metrics``), for runs that
differ only in their true plant (a Monte Carlo's draws); runs that differ otherwise are
grouped (one group per law, magnitude, reference, step, ...). Within a group the draws are
packed into blocks of ``LANES`` draws, structure of arrays: one row of a block's float
array per state variable, one column per draw. Every step of a block runs the two halves
of ``compiled.loop.step`` (the compiled engine's step, the one description of it: the
controller's sample, ``control``, then the plant's motion, ``motion``), each for all its
draws in one loop, which LLVM vectorises four draws wide (AVX2) or eight (AVX-512,
``vector_math.target``): sine, cosine, tanh,
asin and atan2 are arithmetic there, not calls (``compiled.vector_math``,
``compiled.vector_kernels``), and the plant's RK4 step is
``compiled.vector_plant``'s (every attitude column by rotation from sines and cosines the
draw carries, computed again from its angles every ``vector_plant.RESYNC`` steps). The
reference and the disturbance, which every draw of a group shares, are evaluated once per
step, by glibc as in the compiled engine; the values that choose a branch, the same for
every draw of a group (the law's kind, the attitude derivative: LOOP_MODES, a law's
MODES), are constants of the group's generated module. The blocks run in parallel threads
(Python's, each block's loop without the GIL).

A run's largest tilt, position error and body rate are tracked every step (how near it
came to an edge of its verdict, or of the rotated columns' range: ``LockstepResult``).
A draw that leaves the domain or the position bound stops there, with its status, time and
plant state as the compiled engine reports them (its lane keeps computing a copy of a live
lane's state, whose results are discarded: the other lanes of its block go on). Its metrics
are those of the rows it recorded.

Not bit for bit: the vector math is accurate to 1-4 ulp (``vector_math``), glibc's nearly
to the rounding, the RK4's rotated columns and the fused multiply-adds (fastmath
"contract") round otherwise, so the draws agree with the compiled engine's to round-off,
the metrics to <= 1e-9 relative
(``harness.studies.agreement`` checks it, and runs again on the compiled engine any draw
whose verdict differs). :func:`problem` says in one line why the engine cannot run here
(no AVX2, a law or set-up the compiled engine refuses), None when it can.

The entry points are generated per law, layout, sub-step count and modes into the compile
cache, as ``compiled.module`` does for the compiled engine, and cached by numba.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from types import ModuleType

import numpy as np

from .. import signals
from ..controllers import controller as controller_entry
from ..controllers.cascade import law_rate
from ..experiment import Experiment
from . import arguments as compiled_arguments
from . import module as compiled_module
from .engine import (
    CACHE_DIR,
    HOVER,
    SINK_WIDTH,
    T_ON,
    BatchResult,
    _announce,
    _call,
    _loaded,
    _name,
    batch_windows,
    metrics_of,
    pack_arguments,
)
from .engine import loop_module as compiled_loop_module
from .vector_math import problem as vector_math_problem

LANES = 32  # draws per block: a block's state (~100 floats a draw) stays in the L1 cache
# The loop arguments that differ between the draws of a group (the rest is shared).
PER_DRAW = ("s", "damping", "input_gains")
CARRY = ("s", "y", "ref", "d", "command", "outer", "inner", "f_phi", "f_theta", "t_prev",
         "g1")
SHARED = ("ref", "d", "t_prev")  # parts of the loop's state every draw of a group shares
# The loop arguments that choose a branch of the step (the attitude derivative), and the
# law constants that do (a law module's MODES, positions in its constants: kernels.law's
# kind) in both loops: constants of the generated module, so that a branch on a value every
# draw shares is decided when it is compiled, not computed both ways for every draw.
LOOP_MODES = ("derivative",)
LAW_CONSTANTS = ("k_outer", "k_inner")
# g1: vector_plant's attitude_state (the column, then the sines and cosines it is made of).
WIDTHS = {"s": 12, "y": 18, "ref": 12, "d": 6, "command": 11, "f_phi": 4, "f_theta": 4,
          "t_prev": 0, "g1": 9}


def problem(controller: str = "mrise", sensor: object = None,
            rotors: object = None) -> tuple[str, str] | None:
    """(name, reason) of why the batch engine cannot run this, or None."""
    unsupported = compiled_arguments.unsupported(controller, sensor, rotors)
    if unsupported is not None:
        return unsupported[0], unsupported[1].replace("compiled engine", "batch engine")
    why = vector_math_problem()
    if why is not None:
        return "engine", why
    return None


@dataclass(frozen=True)
class BlockLayout:
    """Where each part of a draw's state and parameters sits in a block: one row of
    ``LANES`` floats per value."""

    law_width: int  # the law's state (len(INITIAL_STATE))

    @property
    def fields(self) -> tuple[tuple[str, int], ...]:
        per_draw = [(name, WIDTHS.get(name, self.law_width)) for name in CARRY
                    if name not in SHARED]
        return (*per_draw, ("damping", 6), ("input_gains", 8), ("alive", 1), ("status", 1),
                ("tilt", 1), ("position2", 1), ("rate", 1))

    def offset(self, name: str) -> int:
        k = 0
        for field, width in self.fields:
            if field == name:
                return k
            k += width
        raise KeyError(name)

    @property
    def rows(self) -> int:
        return sum(width for _, width in self.fields)


def _load(layout: BlockLayout, name: str, width: int | None = None) -> str:
    o = layout.offset(name)
    w = dict(layout.fields)[name] if width is None else width
    return "(" + "".join(f"W[{(o + j) * LANES} + c], " for j in range(w)) + ")"


def _set(layout: BlockLayout, name: str, value: str, indent: str) -> str:
    o = layout.offset(name)
    return "".join(f"{indent}W[{(o + j) * LANES} + c] = {value}[{j}]\n"
                   for j in range(dict(layout.fields)[name]))


def _loads(layout: BlockLayout, *names: str) -> str:
    """A lane's values of `names`, each a local of its name (a step's lane loop)."""
    return "".join(f"            {name} = {_load(layout, name)}\n" for name in names)


def _stores(layout: BlockLayout, *names: str) -> str:
    """The locals n_<name> of `names` stored as the lane's values."""
    return "".join(_set(layout, name, f"n_{name}", "            ") for name in names)


Modes = tuple[tuple[tuple[str, int], float], ...]


def modes_of(law: ModuleType, args: tuple) -> Modes:
    """The values of a run's modes (LOOP_MODES and the law's MODES in LAW_CONSTANTS), by
    (argument, position), from its loop arguments ``args``."""
    values = dict(zip(compiled_module.ROW_NAMES, args, strict=True))
    return (*(((name, 0), float(values[name])) for name in LOOP_MODES),
            *(((name, j), float(values[name][j])) for name in LAW_CONSTANTS
              for j in getattr(law, "MODES", ())))


def source(law: ModuleType, layout: compiled_module.Layout, substeps: int,
           modes: Modes = ()) -> str:
    """The generated module of the batch engine for `law`, `layout`, `substeps` and the
    values of its `modes` (``modes_of``)."""
    update, rate = law.update, law_rate(law)
    block = BlockLayout(len(law.INITIAL_STATE))
    shared = ", ".join(name if name not in PER_DRAW else f"_{name}"
                       for name, _, _ in layout.fields)
    ref_imports, ref_dispatcher = signals.dispatcher_source("reference", "_REFERENCE")
    dist_imports, dist_dispatcher = signals.dispatcher_source("disturbance", "_DISTURBANCE")
    imports = "\n".join(dict.fromkeys(ref_imports + dist_imports))
    control_loads = _loads(block, "y", "outer", "inner", "f_phi", "f_theta")
    control_stores = _stores(block, "command", "outer", "inner", "f_phi", "f_theta")
    motion_loads = _loads(block, "s", "command", "g1", "damping", "input_gains")
    motion_stores = _stores(block, "s", "y", "g1")
    alive, status = block.offset("alive") * LANES, block.offset("status") * LANES
    tilt, position2 = block.offset("tilt") * LANES, block.offset("position2") * LANES
    spin, angle = block.offset("rate") * LANES, block.offset("s") + 6
    return f'''"""The batch engine's block loop for the law update
{update.__module__}.{update.__qualname__}, {substeps} sub-step(s), {LANES} draws a block,
generated by mrise_fmu.compiled.batch; modes (constants here) {dict(modes) or "none"}. Not
to be edited: a new file is written when the law, the layout or this text changes."""

import numba

import mrise_fmu.compiled.engine as _compiled
import mrise_fmu.compiled.batch as _batch
import mrise_fmu.compiled.loop as _loop
import mrise_fmu.compiled.vector_plant as _vector_plant
import mrise_fmu.kernels.cascade as _cascade
import {update.__module__} as _update_module
import {rate.__module__} as _rate_module
{imports}

_LAW_START = {law.INITIAL_STATE!r}
_VECTOR = _batch.vector_kernels(_update_module.{update.__name__}, _rate_module.{rate.__name__})
_CONTROL = _VECTOR.function(_loop.control)
_MOTION = _VECTOR.function(_loop.motion)
_UPDATE = _VECTOR.function(_update_module.{update.__name__})
_RATE = _VECTOR.function(_rate_module.{rate.__name__})
_ATTITUDE = _VECTOR.function(_vector_plant.attitude_state)
_RESYNC = _vector_plant.RESYNC
_SUBSTEPS = {int(substeps)}
_LANES = {LANES}


@_compiled.register_jitable
{ref_dispatcher}

@_compiled.register_jitable
{dist_dispatcher}


@_compiled.register_jitable
def _arguments(a):
    return {layout.unpack_source(dict(modes))}


@_compiled.register_jitable
def _park(W, final, times, t):
    """After a step in which a lane stopped: each live draw whose step stopped ends there
    (its status, time and plant state out); then every lane without a live draw is given a
    live lane's state, whose results are never kept (a stopped lane's values, inf or NaN,
    would send the vector functions down their slow path). Returns the live draws."""
    donor, alive = -1, 0
    for c in range(_LANES):
        if W[{alive} + c] != 0.0:
            if W[{status} + c] != 0.0:
                W[{alive} + c] = 0.0
                times[c] = t
                for j in range(12):
                    final[c, j] = W[({block.offset("s")} + j) * _LANES + c]
                final[c, 12] = W[{status} + c]
            else:
                donor = c
                alive += 1
    if donor >= 0:
        for c in range(_LANES):
            if W[{alive} + c] == 0.0:
                for j in range({block.offset("alive")}):
                    W[j * _LANES + c] = W[j * _LANES + donor]
    return alive


# fastmath "contract" only: a * b + c as one fused multiply-add (round-off apart, as the
# vector math is); no reassociation, which would undo sincos's reductions. nogil: the
# blocks run in Python threads (simulate_lockstep), not in a numba prange loop, whose
# freshly compiled body fused otherwise than the one numba loads from its cache.
@numba.njit(cache=True, nogil=True, error_model="numpy", fastmath={{"contract"}})
def _block(a, W, sinks, final, times):
    ({shared},) = _arguments(a)
    decay = _cascade.filter_decay(omega, h)
    ref, d, t_prev = (0.0,) * 12, (0.0,) * 6, 0.0
    alive = 0
    for c in range(_LANES):
        s = {_load(block, "s")}
        damping = {_load(block, "damping")}
        input_gains = {_load(block, "input_gains")}
        carry = _loop.start(t0, s, damping, input_gains, nominal, ref_code, ref_p, ramp,
                            dist_code, dist_p, _LAW_START, _REFERENCE, _DISTURBANCE)
        ref, d, t_prev = carry[2], carry[3], carry[9]
{_set(block, "y", "carry[1]", "        ")}{_set(block, "command", "carry[4]", "        ")}\
{_set(block, "outer", "carry[5]", "        ")}{_set(block, "inner", "carry[6]", "        ")}\
{_set(block, "f_phi", "carry[7]", "        ")}{_set(block, "f_theta", "carry[8]", "        ")}\
        g1 = _ATTITUDE(s[6], s[7], s[8])  # the start's column, and its sines and cosines
{_set(block, "g1", "g1", "        ")}\
        if W[{alive} + c] != 0.0:
            alive += 1
            _loop.record(sinks[c], 0, t0, carry[1], carry[2], carry[4], carry[3])
    to_record = every
    for k in range(n):
        failed = 0
        # The step's two halves, each a loop over the block's draws: fewer values live
        # at once than in one loop over the whole step (fewer spilled to the stack).
        for c in range(_LANES):
{control_loads}\
            n_command, n_outer, n_inner, n_f_phi, n_f_theta = _CONTROL(
                k, h, t0, y, ref, outer, inner, f_phi, f_theta, t_prev, k_outer, k_inner,
                nominal, omega, decay, derivative, _UPDATE, _RATE)
{control_stores}\
        # The signals at the step's end, the same for every draw: once (glibc, as in the
        # compiled engine), not in the loop.
        ref_next, d_next = _loop.signals(k, h, t0, ref_code, ref_p, ramp, dist_code, dist_p,
                                         _REFERENCE, _DISTURBANCE)
        for c in range(_LANES):
{motion_loads}\
            status, n_s, n_y, _, _, n_g1 = _MOTION(
                h, bound2, s, d, ref_next, d_next, command, g1, damping, input_gains,
                _SUBSTEPS)
{motion_stores}\
            # Unconditional stores only (a store under a mask is a slow masked store): a
            # stopped draw's lane is given a live lane's state by _park, and its own
            # state, the one the compiled engine reports, saved there first.
            W[{status} + c] = float(status)
            failed += status != 0
            # The run's largest tilt and squared position error, every step (how near the
            # draw came to the domain's edge and to the bound: near them, the verdict is
            # checked on the compiled engine, harness.studies.batch_runner).
            W[{tilt} + c] = max(W[{tilt} + c], abs(n_s[6]), abs(n_s[7]))
            e0, e1, e2 = n_y[0] - ref_next[0], n_y[1] - ref_next[1], n_y[2] - ref_next[2]
            W[{position2} + c] = max(W[{position2} + c], e0 * e0 + e1 * e1 + e2 * e2)
            # and its largest body rate (a sub-step's turn beyond vector_math.SMALL_ANGLE
            # leaves the rotated columns' range: the batch runner checks it too).
            W[{spin} + c] = max(W[{spin} + c], abs(n_s[9]), abs(n_s[10]), abs(n_s[11]))
        t_prev = t0 + k * h
        ref, d = ref_next, d_next
        t = t0 + (k + 1) * h
        if failed:
            alive = _park(W, final, times, t)
            if alive == 0:
                break
        if (k + 1) % _RESYNC == 0:  # the carried sines and cosines, from the angles again
            for c in range(_LANES):
                g1 = _ATTITUDE(W[{angle * LANES} + c], W[{(angle + 1) * LANES} + c],
                               W[{(angle + 2) * LANES} + c])
{_set(block, "g1", "g1", "                ")}        to_record -= 1
        if to_record == 0:
            to_record = every
            for c in range(_LANES):
                if W[{alive} + c] != 0.0:
                    _loop.record(sinks[c], 0, t, {_load(block, "y")},
                                 ref, {_load(block, "command")}, d)
    return alive
'''


def vector_kernels(update, rate):
    """The copies of the kernels and of the law's functions, with vector math (made once
    per process; ``compiled.vector_kernels``)."""
    from .vector_kernels import relinked

    return relinked((update.__module__, rate.__module__))


def module_name(law: ModuleType, layout: compiled_module.Layout, substeps: int,
                modes: Modes = ()) -> tuple[str, str]:
    """(name, text) of the generated module (named by a hash of its text and of the law's
    and the kernels' sources, as ``compiled.module`` names its own)."""
    text = source(law, layout, substeps, modes)
    slug = compiled_module.re.sub(r"[^a-z0-9]+", "_", law.update.__module__.lower()).strip("_")
    return f"mrise_batch_{slug}_{compiled_module._digest(text, law)}", text


def load(law: ModuleType, layout: compiled_module.Layout, substeps: int,
         modes: Modes = ()) -> ModuleType:
    """The generated module, imported once per process (RuntimeError with the reason where
    its loops cannot run: ``vector_math.problem``)."""
    why = vector_math_problem()
    if why is not None:
        raise RuntimeError(why)
    name, text = module_name(law, layout, substeps, modes)
    if name in sys.modules:
        return sys.modules[name]
    return compiled_module.load_text(name, text, CACHE_DIR)


# -- the driver -----------------------------------------------------------------------------

ROW_INDEX = {name: k for k, name in enumerate(compiled_module.ROW_NAMES)}


@dataclass
class LockstepResult(BatchResult):
    """A ``BatchResult``, and how near the run came to the edges of its verdict: its largest
    |roll| or |pitch| and its largest position error over every step it took (the domain
    ends at pi/2, the bound at ``Experiment.error_bound``), and to the edge of the rotated
    columns' range (its largest body rate: ``vector_plant``)."""

    largest_tilt: float = 0.0
    largest_position_error: float = 0.0
    largest_rate: float = 0.0  # rad/s, the largest |p|, |q| or |r| at a step's end


def _group_key(sc: Experiment, args: tuple, layout: compiled_module.Layout) -> tuple:
    """Runs with equal keys share a block loop: the same law and layout, and every loop
    argument but the per-draw ones equal."""
    shared = tuple(v for (name, _, _), v in zip(layout.fields, args, strict=True)
                   if name not in PER_DRAW)
    return (compiled_module.law_key(controller_entry(sc.controller).law), layout,
            int(sc.substeps), shared)


def simulate_lockstep(scenarios: Sequence[Experiment], threads: int | None = None,
                      t_on: Sequence[float | None] | float | None = None,
                      hover_thrust: Sequence[float] | None = None) -> list[LockstepResult]:
    """``compiled.simulate_batch``'s results for `scenarios`, computed in lock-step blocks
    (see the module docstring); ``hover_thrust``: each run's true m g, for the metrics'
    ``U1_hover_dev_rms`` (as ``compute_metrics``). Raises ``ParameterError`` as
    ``simulate_batch`` does, and RuntimeError with the reason where the batch engine's loops
    cannot run (``vector_math.problem``)."""
    import numba

    scenarios = list(scenarios)
    if not scenarios:
        return []
    windows = batch_windows(scenarios, t_on, hover_thrust)
    loops = [compiled_arguments.loop_arguments(sc) for sc in scenarios]
    layouts = [compiled_module.Layout.of(args) for args in loops]
    groups: dict[tuple, list[int]] = {}
    for c, sc in enumerate(scenarios):
        groups.setdefault(_group_key(sc, loops[c], layouts[c]), []).append(c)
    out = _Outputs(len(scenarios))
    workers = threads or numba.config.NUMBA_NUM_THREADS
    for members in groups.values():
        first = scenarios[members[0]]
        law = controller_entry(first.controller).law
        compiled_loop_module(first, layouts[members[0]])  # the law's functions jitable
        entry = load(law, layouts[members[0]], int(first.substeps),
                     modes_of(law, loops[members[0]]))
        _announce(entry._block)
        _run_group(entry, members, loops, windows, hover_thrust, out, workers)
    results = []
    for c, sc in enumerate(scenarios):
        state = tuple(float(v) for v in out.states[c])
        outcome = compiled_arguments.outcome_of(sc, int(out.status[c]), float(out.times[c]),
                                                state)
        metrics = metrics_of(out.sinks[c], windows[c] is not None, hover_thrust is not None)
        results.append(LockstepResult(*outcome, state, metrics, float(out.tilt[c]),
                                      math.sqrt(out.position2[c]), float(out.rate[c])))
    return results


class _Outputs:
    """What each run of a call ends with, in the order of its scenarios."""

    def __init__(self, n: int) -> None:
        self.status = np.zeros(n, np.int64)
        self.times = np.full(n, -1.0)
        self.states = np.zeros((n, 12))
        self.sinks = np.zeros((n, SINK_WIDTH))
        self.tilt = np.zeros(n)
        self.position2 = np.zeros(n)
        self.rate = np.zeros(n)


def _run_group(entry: ModuleType, members: list[int], loops: list[tuple],
               windows: list[float | None], hover: Sequence[float] | None,
               out: _Outputs, workers: int) -> None:
    """The runs `members` (one group) in blocks of LANES, the last block padded with copies
    of its last run (lanes without a live draw), on `workers` threads, a block at a time
    (blocks differ in length: divergence)."""
    _, a = pack_arguments(loops[members[0]])
    block = BlockLayout(len(entry._LAW_START))
    n_blocks = -(-len(members) // LANES)
    W = np.zeros((n_blocks, block.rows * LANES))
    sinks = np.zeros((n_blocks, LANES, SINK_WIDTH))
    final = np.zeros((n_blocks, LANES, 13))  # a stopped run's plant state, then its status
    stop = np.full((n_blocks, LANES), -1.0)  # its time
    for k in range(n_blocks * LANES):
        c = members[min(k, len(members) - 1)]
        b, lane = divmod(k, LANES)
        for name in PER_DRAW:
            o = block.offset(name)
            for j, v in enumerate(loops[c][ROW_INDEX[name]]):
                W[b, (o + j) * LANES + lane] = v
        W[b, block.offset("alive") * LANES + lane] = 1.0 if k < len(members) else 0.0
        sinks[b, lane, T_ON] = math.inf if windows[c] is None else float(windows[c])
        sinks[b, lane, HOVER] = 0.0 if hover is None else float(hover[c])

    def run(b: int) -> None:
        _call(entry._block, a, W[b], sinks[b], final[b], stop[b])

    start = 0
    if _name(entry._block) not in _loaded:  # the first call loads (or compiles) it: alone
        run(0)
        start = 1
    with ThreadPoolExecutor(max_workers=max(1, min(workers, n_blocks - start))) as pool:
        list(pool.map(run, range(start, n_blocks)))

    def row(b: int, lane: int, name: str, width: int = 1) -> np.ndarray:
        o = block.offset(name)
        return W[b, o * LANES + lane:(o + width) * LANES + lane:LANES]

    for k, c in enumerate(members):
        b, lane = divmod(k, LANES)
        out.status[c] = int(final[b, lane, 12])
        if out.status[c]:
            out.times[c] = stop[b, lane]
            out.states[c] = final[b, lane, :12]
        else:
            out.states[c] = row(b, lane, "s", 12)
        out.sinks[c] = sinks[b, lane]
        out.tilt[c] = row(b, lane, "tilt")[0]
        out.position2[c] = row(b, lane, "position2")[0]
        out.rate[c] = row(b, lane, "rate")[0]
