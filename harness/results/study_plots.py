"""Figures of the convergence and comparison studies, drawn from their JSON (never from FMUs)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")  # files only; never a display
import matplotlib.pyplot as plt  # noqa: E402

from harness.results.plots import layer  # noqa: E402
from mrise_fmu.controllers import CONTROLLERS  # noqa: E402

GROUPS = ("X1", "X2", "X3", "X4")
UNITS = {"X1": "m", "X2": "m/s", "X3": "rad", "X4": "rad/s"}
WINDOWS = {"rms": ("whole run", "-"), "rms_after_disturbance": ("after the onset", "--")}
MARKERS = ("o", "s", "^", "D", "v")  # per controller; the line style tells the window


def _style(controller: str, i: int) -> tuple[str, str]:
    entry = CONTROLLERS.get(controller)
    return (entry.colour, entry.label) if entry else (f"C{i}", controller)


def _drawn(i: int, n: int) -> dict[str, object]:
    """The i-th of n laws' line and markers. Their figures often coincide: the first is
    drawn widest with the largest markers, under the next, so every law shows."""
    return {**layer(i, n), "marker": MARKERS[i % len(MARKERS)],
            "markersize": 4.0 + 3.0 * (n - 1 - i) / max(n - 1, 1)}


def figure_convergence(study: dict, tolerance: float = 0.01) -> plt.Figure:
    """Each RMS figure's distance from its h -> 0 limit, |X(h) - X0| / X0, against the step,
    log-log, per controller and window: the slope is the observed order, and the dotted
    line the tolerance below which a figure counts as converged."""
    steps_ms = [h * 1e3 for h in study["steps"]]
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), constrained_layout=True)
    n = len(study["controllers"])
    for ax, group in zip(axes.flat, GROUPS):
        for i, (controller, windows) in enumerate(study["controllers"].items()):
            colour, label = _style(controller, i)
            drawn = _drawn(i, n)
            for window, values in windows.items():
                title, line = WINDOWS[window]
                limit = study["limit"][controller][window][group]
                points = [(h, abs(v - limit) / abs(limit))
                          for h, v in zip(steps_ms, values[group]) if v != limit and limit]
                if points:
                    ax.loglog(*zip(*points), line, color=colour, label=f"{label}, {title}",
                              **drawn)
        ax.axhline(tolerance, color="0.4", linestyle=":", linewidth=0.9)
        ax.set_xticks(steps_ms, [f"{h:g}" for h in steps_ms])
        ax.minorticks_off()
        ax.set_xlabel("communication step h [ms]")
        ax.set_ylabel(f"|RMS {group} - limit| / limit")
        ax.set_title(f"{group} [{UNITS[group]}]")
        ax.grid(True, which="major", linewidth=0.3)
    axes.flat[0].legend(fontsize=7)
    fig.suptitle(f"Step convergence of the RMS figures (dotted: {100 * tolerance:g} %)")
    return fig


def figure_tradeoff(result: dict) -> plt.Figure:
    """Position RMS after the onset against the control effort and against the gain scale
    s, one curve per law; the RISE runs matched on each linearised coefficient as markers.
    RMS of U1 - m g barely moves with the gain; the largest rotor thrust separates it."""
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2), constrained_layout=True)
    efforts = (("control_effort_after_disturbance", "U1_hover_dev_rms",
                "RMS of U1 - m g after the onset [N]"),
               ("command_effort", "peak_rotor_thrust", "largest rotor thrust, X mixer [N]"))

    def effort(point: dict, group: str, key: str) -> float | None:
        return (point.get(group) or {}).get(key)

    by_law: dict[str, list[dict]] = {}
    for point in result["tradeoff"]:
        if point["status"] == "ok":
            by_law.setdefault(point["law"], []).append(point)
    for i, (law, points) in enumerate(by_law.items()):
        colour, label = _style(law, i)
        drawn = _drawn(i, len(by_law))
        for ax, (group, key, xlabel) in zip(axes, efforts):
            pairs = [(effort(p, group, key), p["rms_after_disturbance"]["X1"]) for p in points]
            pairs = [(x, y) for x, y in pairs if x is not None]
            ax.plot([x for x, _ in pairs], [y for _, y in pairs], "-", color=colour,
                    label=label, **drawn)
            ax.set_xlabel(xlabel)
        axes[2].semilogx([p["scale"] for p in points],
                         [p["rms_after_disturbance"]["X1"] for p in points], "-",
                         color=colour, label=label, **drawn)
    markers = {"s2": "h", "s1": "^", "s0": "D"}  # hollow, apart from the laws' MARKERS
    # Older compare results have only the s^2 rule, as "equal_loop_gain".
    matched = result["matched"] if "matched" in result else {"s2": result["equal_loop_gain"]}
    for rule, entry in matched.items():
        run = entry["rise"]
        if run["status"] != "ok":
            continue
        x1 = run["rms_after_disturbance"]["X1"]
        for ax, (group, key, _) in zip(axes, efforts):
            x = effort(run, group, key)
            if x is not None:
                ax.plot(x, x1, markers.get(rule, "s"), color=_style("rise", 1)[0],
                        fillstyle="none", markersize=9, zorder=10,
                        label=f"RISE matched on {rule.replace('s', 's^')}")
    scales = sorted({p["scale"] for p in result["tradeoff"]})
    axes[2].set_xticks(scales, [f"{v:g}" for v in scales])
    axes[2].minorticks_off()
    axes[2].set_xlabel("gain scale s (k_s1, k_s2 times s)")
    for ax in axes:
        ax.set_ylabel("RMS X1 after the onset [m]")
        ax.grid(True, linewidth=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("MRISE against RISE: position error against control effort and gain")
    return fig
