"""Figures of a simulation like the paper's Fig. 4/5 (PNG).

(a) 3-D desired vs actual tip path, (b) error components vs time,
(c) tendon lengths with their limits without disturbance, (d) with
disturbance.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tdcr_sys.plotting.style import SEGMENT_COLORS, new_figure, save_figure

__all__ = [
    "plot_tracking",
    "plot_error",
    "plot_tendons",
    "paper_figure",
    "write_figures",
    "figure_names",
    "FIGURE_FILES",
]


def plot_tracking(ax, result, backbones: int = 4):
    """(a) Desired and actual tip paths in 3-D, mm, with a few backbone shapes.

    Parameters
    ----------
    ax : mpl_toolkits.mplot3d.Axes3D
        Target axes.
    result : SimulationResult
        The run.
    backbones : int, optional
        Number of robot shapes drawn along the run.
    """
    p, pd = result.outputs["p"], result.outputs["p_d"]
    ax.plot(*pd, "r--", lw=1.2, label="desired $P_d$")
    ax.plot(*p, "b-", lw=1.0, label="actual $P$")
    robot = result.system.robot
    psi = result.outputs["psi"]
    for k in np.linspace(0, psi.shape[1] - 1, backbones).astype(int):
        pts = robot.backbone(psi[:, k], 10)
        ax.plot(*pts.T, color="0.5", lw=0.8)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    ax.set_title("(a) tracking")
    ax.legend(loc="upper left", fontsize=7)


def plot_error(ax, result):
    """(b) Position error components e_x, e_y, e_z and ``|e|`` vs time, mm.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Target axes.
    result : SimulationResult
        The run.
    """
    t, e = result.time, result.outputs["e"]
    for i, lab in enumerate("xyz"):
        ax.plot(t, e[i], lw=1.0, label=f"$e_{lab}$")
    ax.plot(t, np.linalg.norm(e, axis=0), "k:", lw=1.0, label="|e|")
    ts = result.metrics.get("settling_time_s")
    if ts is not None:
        ax.axvline(ts, color="0.6", lw=0.8)
        ax.annotate(
            f"|e| < 1 mm from {ts:.2f} s",
            (ts, 0),
            xytext=(5, 10),
            textcoords="offset points",
            fontsize=7,
        )
    ax.set_xlabel("time [s]")
    ax.set_ylabel("error [mm]")
    ax.set_title("(b) position error")
    ax.legend(fontsize=7, ncol=4)
    ax.grid(alpha=0.3)
    # |e| on a log scale: the 1 mm settling band is invisible at the start's 80 mm
    ins = ax.inset_axes([0.42, 0.3, 0.55, 0.4])
    ins.semilogy(t, np.maximum(np.linalg.norm(e, axis=0), 1e-9), "k-", lw=0.7)
    ins.axhline(1.0, color="tab:red", lw=0.7, ls="--")
    ins.set_ylim(1e-6, None)
    ins.set_title("|e| [mm], log scale; dashed: 1 mm", fontsize=7)
    ins.tick_params(labelsize=6)
    ins.grid(alpha=0.3, which="both")


def plot_tendons(ax, result, title: str):
    """(c)/(d) Tendon lengths vs time with the limits of eq. 16, mm.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Target axes.
    result : SimulationResult
        The run.
    title : str
        Panel title.
    """
    robot = result.system.robot
    m = robot.tendons_per_segment
    t, q = result.time, result.outputs["q"]
    lo, hi = robot.tendon_limits()
    for k in range(robot.n_segments):
        c = SEGMENT_COLORS[k % len(SEGMENT_COLORS)]
        for j in range(m):
            i = k * m + j
            ax.plot(
                t,
                q[i],
                color=c,
                lw=0.9,
                ls=("-", "--", ":", "-.")[j % 4],
                label=f"seg {k + 1}" if j == 0 else None,
            )
        ax.axhline(lo[k * m], color=c, lw=0.6, alpha=0.5)
        ax.axhline(hi[k * m], color=c, lw=0.6, alpha=0.5)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("tendon length [mm]")
    ax.set_title(title)
    ax.legend(fontsize=7, ncol=3, loc="upper right")
    ax.grid(alpha=0.3)


def paper_figure(result, companion=None):
    """The 2x2 figure of Fig. 4/5.

    Parameters
    ----------
    result : SimulationResult
        The main run (panels a, b and its own tendon panel).
    companion : SimulationResult, optional
        The run with the other disturbance setting, for the second tendon
        panel (c without / d with disturbance).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = new_figure(11, 8.5)
    ax = fig.add_subplot(2, 2, 1, projection="3d")
    plot_tracking(ax, result)
    plot_error(fig.add_subplot(2, 2, 2), result)
    runs = [result] + ([companion] if companion is not None else [])
    clean = [r for r in runs if r.params.get("disturbance") == "none"]
    dist = [r for r in runs if r.params.get("disturbance") != "none"]
    if clean:
        plot_tendons(fig.add_subplot(2, 2, 3), clean[0], "(c) tendon lengths, no disturbance")
    if dist:
        name = dist[0].params.get("disturbance")
        plot_tendons(fig.add_subplot(2, 2, 4), dist[0], f"(d) tendon lengths, {name} disturbance")
    fig.suptitle(f"{result.params.get('scenario')} trajectory, Kp = {result.params.get('kp')}")
    fig.tight_layout()
    return fig


# The figure files of a run, by panel (``{name}`` is the scenario's name).
FIGURE_FILES = {
    "figure": "{name}_figure.png",
    "a": "{name}_a_tracking.png",
    "b": "{name}_b_error.png",
    "c": "{name}_c_tendons.png",
    "d": "{name}_d_tendons.png",
}


def figure_names(name: str) -> list[str]:
    """File names of every figure :func:`write_figures` may write for a run called ``name``.

    Parameters
    ----------
    name : str
        The run's name (its scenario).
    """
    return [pattern.format(name=name) for pattern in FIGURE_FILES.values()]


def write_figures(result, out_dir, companion=None) -> list[Path]:
    """Write the paper-style figure and its panels as PNG files into ``out_dir``.

    Parameters
    ----------
    result : SimulationResult
        The main run.
    out_dir : str or Path
        Folder (must exist).
    companion : SimulationResult, optional
        Run with the other disturbance setting (panel c or d).

    Returns
    -------
    list of Path
        Files written.
    """
    out = Path(out_dir)
    name = result.params.get("scenario", "run")
    files = []
    files.append(save_figure(paper_figure(result, companion), out / _file("figure", name)))
    fig = new_figure(6, 5)
    plot_tracking(fig.add_subplot(projection="3d"), result)
    files.append(save_figure(fig, out / _file("a", name)))
    fig = new_figure(7, 4)
    plot_error(fig.add_subplot(), result)
    fig.tight_layout()
    files.append(save_figure(fig, out / _file("b", name)))
    for run in [result] + ([companion] if companion is not None else []):
        clean = run.params.get("disturbance") == "none"
        fig = new_figure(7, 4)
        label = (
            "(c) no disturbance" if clean else f"(d) {run.params.get('disturbance')} disturbance"
        )
        plot_tendons(fig.add_subplot(), run, f"tendon lengths, {label}")
        fig.tight_layout()
        files.append(save_figure(fig, out / _file("c" if clean else "d", name)))
    return files


def _file(panel: str, name: str) -> str:
    return FIGURE_FILES[panel].format(name=name)
