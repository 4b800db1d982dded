"""The gains report (`mrise gains`): linearised poles, damping, the letter's gain conditions."""

from __future__ import annotations

from mrise_fmu.analysis import gain_conditions, loop_poles, warnings_for
from mrise_fmu.controllers import Gains
from mrise_fmu.experiment import LETTER


def _fmt(p: complex) -> str:
    return f"{p.real:8.2f}" if abs(p.imag) < 1e-9 else f"{p.real:8.2f} {p.imag:+.2f}j"


def report(gains: Gains, magnitude: float = LETTER.magnitude, unc: float = LETTER.unc
           ) -> tuple[str, list[str]]:
    """The report text and its warnings."""
    lines = ["gains: " + ", ".join(f"{k}={v:g}" for k, v in gains.to_mapping().items()), ""]
    warnings: list[str] = []
    for law in ("mrise", "rise"):
        outer, inner = loop_poles(gains, law)
        for loop in (outer, inner):
            lines.append(f"{law:5s} {loop.loop:5s} loop: poles " + ", ".join(map(_fmt, loop.poles))
                         + f"   damping {loop.damping:.3f}   slowest decay "
                         f"{loop.slowest_rate:.2f} 1/s")
        warnings += warnings_for(outer, inner)
    gc = gain_conditions(gains, magnitude=magnitude, unc=unc)
    lines += [
        "",
        f"gain conditions (33)-(35), helix, i = {magnitude:g}, unc = {unc:g}:",
        f"  (33) eta1 = {gc.eta1:.3f}: holds for any rho(||z1||) < {gc.rho1_max:.3f}",
        f"  (34) eta2 = {gc.eta2:.3f}: holds for any rho(||z2||) < {gc.rho2_max:.3f}",
        f"  (35) beta1 = {gains.beta1:g} vs zeta_N1d = {gc.zeta_N1d:.3f}: "
        + ("holds" if gc.beta1_ok else "VIOLATED"),
        f"  (35) beta2 = {gains.beta2:g} vs zeta_N2d = {gc.zeta_N2d:.3f}: "
        + ("holds" if gc.beta2_ok else "VIOLATED"),
        f"  (35) k_u1 = {gains.k_u1:g}, k_u2 = {gains.k_u2:g} >= epsilon (unknown, < 1): "
        + ("holds for any epsilon" if gc.k_u_ok else "holds only if epsilon <= "
           f"{min(gains.k_u1, gains.k_u2):g}"),
        "  rho is not given by the letter, so (33)-(34) cannot be checked numerically.",
    ]
    if not gc.beta1_ok:
        warnings.append("beta1 is below the disturbance bound of (35)")
    if not gc.beta2_ok:
        warnings.append("beta2 is below the disturbance bound of (35)")
    return "\n".join(lines), warnings
