"""The figure of a simulation: planned against simulated CoM (x, y, z, and the error) and the
ground forces of both feet (vertical and forward), with the fall marked. Object-oriented
matplotlib on the Agg canvas, as :mod:`footplan.viz.figures` (``pyplot`` is never imported)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from footplan.viz.figures import COM_COLOUR, LEFT_COLOUR, RIGHT_COLOUR

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from footplan.sim.metrics import SimulationLog, SimulationMetrics

SIDE_COLOURS = (LEFT_COLOUR, RIGHT_COLOUR)


def simulation_figure(log: SimulationLog, metrics: SimulationMetrics, *, title: str) -> Figure:
    """Six panels: CoM x, y, z planned (dashed) and simulated (solid); CoM error (mm); vertical
    and forward ground force of each foot, planned (dashed) and simulated (solid)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11.0, 8.0), layout="constrained")
    axes = fig.subplots(3, 2, sharex=True)
    t = log.time_s
    for k, (ax, name) in enumerate(zip(axes[:, 0], ("x", "y", "z"), strict=True)):
        ax.plot(t, log.com_position_plan[:, k], "--", color="#888888", lw=1.2, label="plan")
        ax.plot(t, log.com_position[:, k], "-", color=COM_COLOUR, lw=1.0, label="simulated")
        ax.set_ylabel(f"CoM {name} (m)")
    axes[0, 0].legend(loc="best", fontsize=8)
    err = log.com_error * 1e3
    axes[0, 1].plot(t, err, color=COM_COLOUR, lw=1.0)
    axes[0, 1].set_ylabel("CoM error (mm)")
    axes[0, 1].set_yscale(
        "log" if np.nanmax(err) > 50.0 * max(np.nanmedian(err), 1e-3) else "linear"
    )
    for i in range(2):
        c = SIDE_COLOURS[i]
        axes[1, 1].plot(t, log.force_plan[:, i, 2], "--", color=c, lw=1.0)
        axes[1, 1].plot(t, log.force[:, i, 2], "-", color=c, lw=0.8)
        axes[2, 1].plot(t, log.force_plan[:, i, 0], "--", color=c, lw=1.0)
        axes[2, 1].plot(t, log.force[:, i, 0], "-", color=c, lw=0.8)
    axes[1, 1].set_ylabel("vertical force (N)")
    axes[2, 1].set_ylabel("forward force (N)")
    for ax in axes[2, :]:
        ax.set_xlabel("t (s)")
    if metrics.fell and metrics.fall_time_s is not None:
        for ax in axes.ravel():
            ax.axvline(metrics.fall_time_s, color="#d62728", lw=1.0, ls=":")
    for ax in axes.ravel():
        ax.grid(True, lw=0.3, alpha=0.5)
    fall = (
        f"fell at {metrics.fall_time_s:.2f} s ({metrics.fall_reason})"
        if metrics.fell and metrics.fall_time_s is not None
        else "no fall"
    )
    fig.suptitle(
        f"{title}: CoM error max {metrics.com_error_max_m * 1e3:.2f} mm, RMS "
        f"{metrics.com_error_rms_m * 1e3:.2f} mm; slip {metrics.slip_max_m * 1e3:.2f} mm; "
        f"{metrics.lift_offs} lift-offs; {fall}\nleft foot blue, right red; dashed: plan",
        fontsize=10,
    )
    return fig
