"""A fair MRISE-against-RISE comparison (``mrise compare``).

Equal nominal gains are not equal loops. Linearised about r = 0, MRISE's robust
term (k_u ||u|| + beta) tanh(r/eps) adds beta/eps (and k_u ||u|| / eps) to the
gain k_s + 1 on r, while RISE's beta tanh(e2/eps) acts on e2, not on r. Two
comparisons follow:

(a) equal linearised loop gain: RISE with k_s + beta/eps in each loop (k_s1 +
    beta1/eps, k_s2 + beta2/eps) against MRISE with k_s;
(b) a trade-off: both laws with k_s1 and k_s2 scaled together by s (default 0.5
    to 4 times the tuned gains), position RMS after the disturbance onset
    against the control effort there (RMS of U1 - m g and of ||U2||). A law is
    better only where its curve lies below the other's at equal effort.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

from harness.studies.convergence import RunFigures, run_cases
from harness.studies.sweep import Case, Executor, Row
from mrise_fmu.controllers import Gains

DEFAULT_SCALES = tuple(round(2.0 ** (k / 2), 3) for k in range(-2, 5))  # 0.5 ... 4, ratio sqrt 2
LAWS = ("mrise", "rise")

def equal_loop_gain(gains: Gains) -> Gains:
    """RISE's gains with MRISE's linearised gain on r: k_s + beta/eps in both loops."""
    return replace(gains, k_s1=gains.k_s1 + gains.beta1 / gains.eps,
                   k_s2=gains.k_s2 + gains.beta2 / gains.eps)


def scaled(gains: Gains, s: float) -> Gains:
    return replace(gains, k_s1=s * gains.k_s1, k_s2=s * gains.k_s2)


def check_scales(scales: Sequence[float]) -> tuple[float, ...]:
    if not scales:
        raise ValueError("--scales: give at least one scale")
    for s in scales:
        if not (math.isfinite(s) and s > 0):
            raise ValueError(f"--scales: {s!r} is not a finite number > 0")
    return tuple(sorted(set(scales)))


@dataclass(frozen=True)
class TradeoffPoint:
    law: str
    scale: float
    run: RunFigures

    def figure(self, key: str) -> float | None:
        """``X1``..``X4`` after the onset, or an effort key after the onset."""
        m = self.run.metrics
        if self.run.status != "ok" or not m or not m.get("rms_after_disturbance"):
            return None
        if key in m["rms_after_disturbance"]:
            return m["rms_after_disturbance"][key]
        return m["control_effort_after_disturbance"][key]


@dataclass(frozen=True)
class CompareResult:
    gains: Gains
    equal_nominal: dict[str, RunFigures]  # law -> run with the same gains
    equal_loop_gain: RunFigures  # RISE with k_s + beta/eps
    tradeoff: tuple[TradeoffPoint, ...]

    def to_json(self) -> dict:
        def figures(run: RunFigures) -> dict:
            m = run.metrics or {}
            return {"status": run.status, "diverged_at": run.diverged_at,
                    "rms_after_disturbance": m.get("rms_after_disturbance"),
                    "control_effort_after_disturbance":
                        m.get("control_effort_after_disturbance")}
        return {
            "gains": self.gains.to_mapping(),
            "equal_nominal_gains": {law: figures(r) for law, r in self.equal_nominal.items()},
            "equal_loop_gain": {"rise_gains": equal_loop_gain(self.gains).to_mapping(),
                                "rise": figures(self.equal_loop_gain)},
            "tradeoff": [{"law": p.law, "scale": p.scale, **figures(p.run)}
                         for p in self.tradeoff],
        }


def _with_gains(base: Case, law: str, gains: Gains, reference: Gains) -> Case:
    """``base`` for ``law`` with the gains that differ from ``reference`` (the preset)."""
    changed = tuple((k, v) for k, v in gains.to_mapping().items()
                    if v != reference.to_mapping()[k])
    return replace(base, controller=law, gains=changed)


def run_compare(executor: Executor, base: Case, scales: Sequence[float],
                on_row: Callable[[Row], None] | None = None) -> CompareResult:
    """Both comparisons for the case ``base`` (its preset's gains are the reference)."""
    gains = Gains.preset(base.preset)
    nominal_cases = {law: _with_gains(base, law, gains, gains) for law in LAWS}
    loop_gain_case = _with_gains(base, "rise", equal_loop_gain(gains), gains)
    point_cases = [(law, s, _with_gains(base, law, scaled(gains, s), gains))
                   for law in LAWS for s in scales]
    done = run_cases(executor, [*nominal_cases.values(), loop_gain_case,
                                *(c for _, _, c in point_cases)], on_row)
    return CompareResult(gains, {law: done[c.case_id] for law, c in nominal_cases.items()},
                         done[loop_gain_case.case_id],
                         tuple(TradeoffPoint(law, s, done[c.case_id])
                               for law, s, c in point_cases))


def _cell(value: float | None, fmt: str = "10.5f") -> str:
    return f"{value:{fmt}}" if value is not None else f"{'-':>10}"


def format_report(result: CompareResult) -> str:
    def row(label: str, run: RunFigures) -> str:
        m = run.metrics or {}
        rms = m.get("rms_after_disturbance") or {}
        eff = m.get("control_effort_after_disturbance") or {}
        status = "" if run.status == "ok" else f"  {run.status} at t = {run.diverged_at}"
        return (f"{label:<24}" + " ".join(_cell(rms.get(g)) for g in ("X1", "X2", "X3", "X4"))
                + " " + _cell(eff.get("U1_hover_dev_rms")) + " " + _cell(eff.get("U2_rms"))
                + status)

    header = (f"{'':<24}" + " ".join(f"{g:>10}" for g in ("X1", "X2", "X3", "X4"))
              + f" {'U1-mg':>10} {'|U2|':>10}")
    lines = ["RMS after the disturbance onset, and control effort there", header,
             row("MRISE (k_s)", result.equal_nominal["mrise"]),
             row("RISE (k_s)", result.equal_nominal["rise"]),
             row("RISE (k_s + beta/eps)", result.equal_loop_gain),
             "", "Trade-off: k_s1 and k_s2 scaled by s", header]
    for p in result.tradeoff:
        lines.append(row(f"{p.law.upper()} s = {p.scale:g}", p.run))
    return "\n".join(lines)
