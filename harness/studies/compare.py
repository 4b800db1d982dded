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

from mrise_fmu.controllers import Gains

from .convergence import RunFigures

DEFAULT_SCALES = tuple(round(2.0 ** (k / 2), 3) for k in range(-2, 5))  # 0.5 ... 4, ratio sqrt 2
LAWS = ("mrise", "rise")

# (controller, gains) -> the run's figures (metrics with the hover-relative effort).
Runner = Callable[[str, Gains], RunFigures]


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


def run_compare(run: Runner, gains: Gains, scales: Sequence[float],
                on_run: Callable[[str, RunFigures], None] | None = None) -> CompareResult:
    def go(label: str, law: str, g: Gains) -> RunFigures:
        result = run(law, g)
        if on_run is not None:
            on_run(label, result)
        return result

    nominal = {law: go(f"{law} (tuned gains)", law, gains) for law in LAWS}
    loop_gain = go("rise (k_s + beta/eps)", "rise", equal_loop_gain(gains))
    points = tuple(TradeoffPoint(law, s, go(f"{law} s = {s:g}", law, scaled(gains, s)))
                   for law in LAWS for s in scales)
    return CompareResult(gains, nominal, loop_gain, points)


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
