"""The letter's time-history figures from result tables (never from FMUs).

- Fig. 1: positions x, y, z against the desired helix (eq. 46) and their errors;
- Fig. 2: attitudes phi, theta, psi against the desired ones and their errors;
- Fig. 3: the control inputs U1, U2 (eq. 21 and 31);
- a 3-D path.

Each figure takes ``{label: table}``, so the same code draws one controller or the
comparison (``mrise run --compare``). Colours come from the registry (colour-blind safe:
the Okabe-Ito palette; desired black). MRISE and RISE track the helix within millimetres,
so in a comparison the first law is drawn widest and lowest and each next one narrower,
dashed and above it: where the lines coincide both still show. Under every compared panel
a difference panel plots the first law minus each other (MRISE - RISE), on the first
law's time grid. A dotted line marks the disturbance onset.

The 4 m start transient of the letter's case sets the scale of every full-length panel, so
each figure ends with zoomed rows (``ZOOMS``): after the start transient (from 5 s to the
onset) and after the onset, where the laws differ, with the RMS of each law in that window
in its legend. A caption line under the title names the case (law, gains preset, unc,
disturbance, step; ``case_caption``). U1 and the three U2 inputs are forces [N]: l U2_phi,
l U2_theta and c U2_psi are the torques of eq. (2).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from harness.cosim.files import atomic_write
from mrise_fmu.controllers import CONTROLLERS
from mrise_fmu.metrics import is_quadrotor_table

if TYPE_CHECKING:
    import matplotlib.pyplot as plt

DESIRED = "black"
FIGURES = ("fig1_positions.png", "fig2_attitudes.png", "fig3_controls.png", "path3d.png")
# Okabe-Ito, without black (desired) and yellow (unreadable on white): for a label the
# registry does not know.
PALETTE = ("#E69F00", "#56B4E9", "#CC79A7", "#009E73", "#0072B2", "#D55E00")
LINESTYLES = ("-", "--", "-.", ":")
TRANSIENT_END = 5.0  # s: the zoomed rows start after the letter's 4 m catch-up


def _pyplot():
    """matplotlib's pyplot, files only, never a display: imported when a figure is drawn,
    not with this module (about 0.5 s, which every `mrise` command would pay)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def case_caption(experiment, laws: str | None = None) -> str:
    """One line naming the case of a figure: law(s), gains preset, uncertainty, disturbance,
    step and recording interval (``experiment``: a mrise_fmu.experiment.Experiment)."""
    e = experiment
    unc = (f"unc {e.unc:g} ({e.uncertainty})" if e.plant is None else "a given plant")
    dist = (f"{e.disturbance} i = {e.magnitude:g} from {e.t_on:g} s" if e.magnitude
            else "no disturbance")
    return (f"{laws or CONTROLLERS[e.controller].label}, {e.preset} gains, {unc}, {dist}, "
            f"{e.trajectory}, start {e.start}, omega_f {e.gains.omega_f:g} rad/s, "
            f"h = {e.step * 1e3:g} ms, recorded every {e.output_interval * 1e3:g} ms")


def zooms(table: np.ndarray, t_on: float | None) -> list[tuple[str, float, float]]:
    """(title, start, stop) of the zoomed windows: after the start transient, after the
    onset (the first only where it is longer than a second)."""
    end = float(table["time"][-1])
    out = []
    before = t_on if t_on is not None and t_on < end else end
    if before - TRANSIENT_END >= 1.0:
        out.append((f"after the start transient ({TRANSIENT_END:g} s to {before:g} s)",
                    TRANSIENT_END, before))
    if t_on is not None and t_on < end:
        out.append((f"after the onset ({t_on:g} s to {end:g} s)", t_on, end))
    return out


def _norm(table: np.ndarray, columns: tuple[str, ...]) -> np.ndarray:
    return np.sqrt(sum(table[c] ** 2 for c in columns))


def _zoom_row(grid_row, results: dict[str, np.ndarray], columns: tuple[str, ...],
              name: str, unit: str, t_on: float | None) -> None:
    """Per zoomed window, the norm of ``columns`` per law with its RMS in the window."""
    first = next(iter(results.values()))
    windows = zooms(first, t_on)
    for (ax, _), window in zip(grid_row, windows):
        title, start, stop = window
        for i, (label, table) in enumerate(results.items()):
            keep = (table["time"] >= start) & (table["time"] <= stop)
            if not keep.any():
                continue
            values = _norm(table[keep], columns)
            rms = float(np.sqrt(np.mean(values ** 2)))
            style = line_style(label, i, len(results))
            style["label"] = f"{label}: RMS {rms:.4g} {unit}"
            ax.plot(table["time"][keep], values, **style)
        ax.set_xlim(start, stop)
        ax.set_title(title, fontsize=9)
        ax.set_ylabel(f"{name} [{unit}]")
        ax.set_xlabel("time [s]")
        ax.grid(True, linewidth=0.3)
        ax.legend(loc="upper right", fontsize=8)
    for ax, _ in grid_row[len(windows):]:
        ax.set_visible(False)


def _colour(label: str, i: int) -> str:
    """A registered controller's colour (by its label), else the i-th of PALETTE."""
    colours = {c.label: c.colour for c in CONTROLLERS.values()}
    return colours.get(label, PALETTE[i % len(PALETTE)])


def layer(i: int, n: int) -> dict[str, object]:
    """The i-th of n compared laws' width and height: the first widest and lowest, each next
    narrower and higher, so lines (and markers) that coincide all stay visible."""
    return {"linewidth": 1.0 + 1.2 * (n - 1 - i) / max(n - 1, 1), "zorder": 2 + i}


def line_style(label: str, i: int, n: int) -> dict[str, object]:
    """How the i-th of n compared laws is drawn: :func:`layer`, and solid, dashed, ... in
    turn, in its registry colour."""
    return {"color": _colour(label, i), "linestyle": LINESTYLES[i % len(LINESTYLES)],
            **layer(i, n), "label": label}


def _difference(reference: np.ndarray, table: np.ndarray, column: str) -> np.ndarray:
    """reference[column] - table[column] on the reference's time grid (NaN past the end of
    `table`, e.g. after it diverged)."""
    other = np.interp(reference["time"], table["time"], table[column], right=np.nan)
    return reference[column] - other


def _plot_differences(ax, results: dict[str, np.ndarray], column: str, unit: str) -> None:
    """The first law minus each other in `column`: the panel under a comparison."""
    labels = list(results)
    reference = results[labels[0]]
    for i, label in enumerate(labels[1:], start=1):
        style = line_style(label, i, len(labels))
        style.update(linewidth=1.0, label=f"{labels[0]} - {label}")
        ax.plot(reference["time"], _difference(reference, results[label], column), **style)
    ax.axhline(0.0, color="0.6", linewidth=0.5, zorder=1)
    ax.set_ylabel(f"\u0394{column} [{unit}]", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.legend(loc="best", fontsize=7)


def _panels(rows: int, columns: int, compared: bool, height: float,
            zoom_rows: int = 0) -> tuple[plt.Figure, list, list]:
    """A grid of `rows` x `columns` panels; with `compared`, each gets a difference panel
    under it; then `zoom_rows` rows of two zoomed panels. Returns the figure, per row a list
    of (main, difference or None) per column, and per zoomed row its two (panel, None)."""
    ratios = [3.0, 1.2] * rows if compared else [1.0] * rows
    tall = height * (rows * (1.4 if compared else 1.0) + 1.2 * zoom_rows) + 0.6
    fig = _pyplot().figure(figsize=(10, tall))
    outer = fig.add_gridspec(2 if zoom_rows else 1, 1, height_ratios=(
        [rows * (1.4 if compared else 1.0), 1.25 * zoom_rows] if zoom_rows else [1]))
    top = outer[0].subgridspec(len(ratios), columns, height_ratios=ratios)
    axes = np.empty((len(ratios), columns), dtype=object)
    for r in range(len(ratios)):
        for c in range(columns):
            share = axes[0, 0] if r or c else None
            axes[r, c] = fig.add_subplot(top[r, c], sharex=share)
            if r < len(ratios) - 1:
                axes[r, c].tick_params(labelbottom=False)
    step = 2 if compared else 1
    grid = [[(axes[r * step, c], axes[r * step + 1, c] if compared else None)
             for c in range(columns)] for r in range(rows)]
    zoom = []
    if zoom_rows:
        bottom = outer[1].subgridspec(zoom_rows, 2, hspace=0.6)
        zoom = [[(fig.add_subplot(bottom[r, c]), None) for c in range(2)]
                for r in range(zoom_rows)]
    return fig, grid, zoom


def _onset(ax, t_on: float | None) -> None:
    if t_on is not None:
        ax.axvline(t_on, color="0.5", linestyle=":", linewidth=0.8)


def _title(fig: plt.Figure, title: str, caption: str) -> None:
    """The title and the case's caption (wrapped to the figure's width) above the panels,
    which are laid out below them."""
    import textwrap

    lines = [title, *textwrap.wrap(caption, width=int(11 * fig.get_figwidth()))]
    fig.suptitle("\n".join(lines), fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 1 - (0.2 * len(lines) + 0.15) / fig.get_figheight()))


def _with_rms(results: dict[str, np.ndarray], columns: tuple[str, ...], unit: str,
              t_on: float | None) -> dict[str, str]:
    """label -> the legend label with the law's RMS of ``columns`` after the onset (over the
    run without one)."""
    out = {}
    for label, table in results.items():
        keep = table["time"] >= t_on if t_on is not None else np.ones(len(table), bool)
        if not keep.any():
            out[label] = label
            continue
        rms = float(np.sqrt(np.mean(_norm(table[keep], columns) ** 2)))
        where = "after the onset" if t_on is not None else "over the run"
        out[label] = f"{label} (RMS {rms:.4g} {unit} {where})"
    return out


def _states_and_errors(results: dict[str, np.ndarray], rows: list[tuple[str, str, str, str]],
                       title: str, t_on: float | None, own_desired: bool,
                       caption: str = "") -> plt.Figure:
    """One row per state: the state against its desired value (left), its error (right),
    each with the laws' difference under it when more than one law is drawn; then the
    zoomed row of the error norm."""
    compared = len(results) > 1
    fig, grid, zoom = _panels(len(rows), 2, compared, 2.4, zoom_rows=1)
    errors = tuple(error for _, _, error, _ in rows)
    unit = rows[0][3]
    legend = _with_rms(results, errors, unit, t_on)
    first = next(iter(results.values()))
    for r, (state, desired, error, unit) in enumerate(rows):
        (left, left_diff), (right, right_diff) = grid[r]
        if not own_desired or desired == "psid":
            left.plot(first["time"], first[desired], color=DESIRED, linewidth=0.8, zorder=1,
                      label="desired")
        for i, (label, table) in enumerate(results.items()):
            style = line_style(label, i, len(results))
            if own_desired and desired != "psid":
                # phi_d, theta_d come out of each controller (eq. 19-20): one per run.
                left.plot(table["time"], table[desired], color=style["color"], linestyle=":",
                          linewidth=0.7, zorder=1, label=f"desired ({label})")
            style["label"] = legend[label]
            left.plot(table["time"], table[state], **style)
            right.plot(table["time"], table[error], **style)
        left.set_ylabel(f"{state} [{unit}]")
        right.set_ylabel(f"{error} [{unit}]")
        if compared:
            _plot_differences(left_diff, results, state, unit)
            _plot_differences(right_diff, results, error, unit)
        for ax in (left, right, left_diff, right_diff):
            if ax is not None:
                _onset(ax, t_on)
                ax.grid(True, linewidth=0.3)
    grid[0][0][0].legend(loc="best", fontsize=8)
    for main, diff in grid[-1]:
        (diff or main).set_xlabel("time [s]")
    norm = "||e||" if len(errors) > 1 else errors[0]
    _zoom_row(zoom[0], results, errors, norm, unit, t_on)
    _title(fig, title, caption)
    return fig


def figure_positions(results: dict[str, np.ndarray], t_on: float | None = None,
                     caption: str = "") -> plt.Figure:
    rows = [("x", "xd", "e_x", "m"), ("y", "yd", "e_y", "m"), ("z", "zd", "e_z", "m")]
    return _states_and_errors(results, rows, "Fig. 1: positions and tracking errors", t_on,
                              own_desired=False, caption=caption)


def figure_attitudes(results: dict[str, np.ndarray], t_on: float | None = None,
                     caption: str = "") -> plt.Figure:
    rows = [("phi", "phi_d", "e_phi", "rad"), ("theta", "theta_d", "e_theta", "rad"),
            ("psi", "psid", "e_psi", "rad")]
    return _states_and_errors(results, rows, "Fig. 2: attitudes and tracking errors", t_on,
                              own_desired=True, caption=caption)


U2 = ("U2_phi", "U2_theta", "U2_psi")


def figure_controls(results: dict[str, np.ndarray], t_on: float | None = None,
                    caption: str = "") -> plt.Figure:
    # U2 are forces: l U2_phi, l U2_theta, c U2_psi are the torques of eq. (2).
    rows = [("U1", "N"), ("U2_phi", "N"), ("U2_theta", "N"), ("U2_psi", "N")]
    compared = len(results) > 1
    fig, grid, zoom = _panels(len(rows), 1, compared, 2.2, zoom_rows=2)
    legend = {name: _with_rms(results, (name,), unit, t_on) for name, unit in rows}
    for [(ax, diff)], (name, unit) in zip(grid, rows, strict=True):
        for i, (label, table) in enumerate(results.items()):
            style = line_style(label, i, len(results))
            style["label"] = legend[name][label]
            ax.plot(table["time"], table[name], **style)
        ax.set_ylabel(f"{name} [{unit}]")
        ax.legend(loc="upper right", fontsize=7)
        if diff is not None:
            _plot_differences(diff, results, name, unit)
        for panel in (ax, diff):
            if panel is not None:
                _onset(panel, t_on)
                panel.grid(True, linewidth=0.3)
    main, diff = grid[-1][0]
    (diff or main).set_xlabel("time [s]")
    _zoom_row(zoom[0], results, ("U1",), "U1", "N", t_on)
    _zoom_row(zoom[1], results, U2, "||U2||", "N", t_on)
    _title(fig, "Fig. 3: control inputs", caption)
    return fig


def figure_path(results: dict[str, np.ndarray]) -> plt.Figure:
    fig = _pyplot().figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    first = next(iter(results.values()))
    ax.plot(first["xd"], first["yd"], first["zd"], color=DESIRED, linewidth=1.0, label="desired")
    for i, (label, table) in enumerate(results.items()):
        ax.plot(table["x"], table["y"], table["z"], **line_style(label, i, len(results)))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(loc="best", fontsize=8)
    ax.set_title("Path in space")
    return fig


def write_figures(results: dict[str, np.ndarray], out_dir: Path, t_on: float | None = None,
                  suffix: str = "", caption: str = "") -> list[Path]:
    """Write the four figures as PNG into `out_dir` (``caption``: the case, under each
    title); returns their paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    # Figures of the letter's signals only: a run without rows or another system has none.
    results = {k: v for k, v in results.items() if len(v) and is_quadrotor_table(v)}
    if not results:
        return []
    figures = (figure_positions(results, t_on, caption),
               figure_attitudes(results, t_on, caption),
               figure_controls(results, t_on, caption), figure_path(results))
    paths = []
    for fig, name in zip(figures, FIGURES, strict=True):
        path = atomic_write(out_dir / name.replace(".png", f"{suffix}.png"),
                            lambda fh, fig=fig: fig.savefig(fh, format="png", dpi=120))
        _pyplot().close(fig)
        paths.append(path)
    return paths
