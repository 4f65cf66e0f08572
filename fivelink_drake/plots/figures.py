"""The paper's Figs. 3 and 4 from walks (matplotlib, Agg backend; degrees in every plot).

* `fig3(log, path, step=None)`: one typical step (Fig. 3) from a `WalkLog` recorded with
  ``WalkerOptions(record_trajectory=True)``: the relative (joint) angles q1..q4 (deg) and their
  rates (deg/s), the torso's absolute angle q5 and its rate in panels of their own, torques
  u1..u4 (N m), and the swing tip's height, the ground height under it and their difference,
  the clearance (m), against the walk's time (s).
* `fig4(states, controllers, path)`: Poincaré sections (Fig. 4), one panel per coordinate:
  pre-impact q2..q5 (deg) against q1 (top row) and q̇2..q̇5 (deg/s) against q̇1 (bottom row),
  each with its own y-scale; colour and marker by the controller that took the step ending in
  the state (blue o: 1, red x: 2).
* Every axis is legible at any walk length (`legible`): plain tick labels (no offset such as
  ``1e-5+2.675e2``), at most `MAX_TICKS` of them, and a span of at least `MIN_SPAN_DEG` (angles)
  or `MIN_SPAN_DEG_S` (rates), so a near-constant series (a settled gait, a 2-step walk) shows a
  sensible range instead of integrator noise.
* `write_walk_plots(log, directory, step_log=None)`: fig3.png and fig4.png for a walk (Fig. 3
  from `step_log`, one re-simulated step, for a walk of the fast engine).
"""
from __future__ import annotations

import math
from pathlib import Path
from ..errors import UserError

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

DEG = 180.0 / math.pi
ANGLE_LABELS = ["q1", "q2", "q3", "q4", "q5"]
RATE_LABELS = ["q̇1", "q̇2", "q̇3", "q̇4", "q̇5"]
TORQUE_LABELS = ["u1 (stance hip)", "u2 (swing hip)", "u3 (stance knee)", "u4 (swing knee)"]
COLOURS = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple"]
# The smallest span an axis shows: about 100x the Drake walker's integrator noise at its default
# accuracy (1e-3 deg, 1e-2 deg/s), below the spread of any walk on rough ground.
MIN_SPAN_DEG = 0.1
MIN_SPAN_DEG_S = 1.0
MAX_TICKS = 5  # tick labels per axis at most: ±xxx.xx labels of a 3.5-inch panel do not run together
# Fig. 4: the controller that took the step ending in a state, as (marker, colour).
CONTROLLER_STYLES = {1: ("o", "tab:blue"), 2: ("x", "tab:red")}
_FALLBACK_MARKERS = "s^v<>dP*"


def _step_samples(log, step=None):
    """(step index, samples of that step) — a middle completed step by default."""
    samples = getattr(log, "samples", None) or []
    if not samples:
        raise UserError("fig3 needs a log recorded with WalkerOptions(record_trajectory=True)")
    recorded = sorted({s[2] for s in samples if s[2] >= 0})
    if step is None:
        done = {r.index for r in log.records if r.failure is None}
        complete = [k for k in recorded if k in done] or recorded
        step = complete[len(complete) // 2]
    chosen = [s for s in samples if s[2] == step]
    if len(chosen) < 2:
        raise UserError(f"step {step} has {len(chosen)} trajectory samples; recorded steps: {recorded}")
    return step, chosen


def step_trajectory(log, step=None, dynamics=None) -> dict:
    """Arrays of one step's trajectory: t (s), x (rad, rad/s), u (N m), tip z, ground z (m)."""
    from ..model.dynamics import SwingDynamics

    step, samples = _step_samples(log, step)
    dyn = dynamics if dynamics is not None else SwingDynamics()
    t = np.array([s[0] for s in samples])
    x = np.array([s[1] for s in samples])
    u = np.array([s[5] for s in samples])
    tip_z, ground_z = np.empty(len(t)), np.empty(len(t))
    for i, s in enumerate(samples):
        rel = dyn.points(s[1][:5])["swing_foot"]
        xw, zw = s[3][0] + rel[0], s[3][1] + rel[1]
        tip_z[i], ground_z[i] = zw, s[6].height(xw)
    controller = next((r.controller for r in log.records if r.index == step), None)
    return {"step": step, "controller": controller, "t": t, "x": x, "u": u, "tip_z": tip_z,
            "ground_z": ground_z, "clearance": tip_z - ground_z}


def fig3(log, path, step=None, dynamics=None, note: str = "") -> Path:
    """Fig. 3: joint angles and rates, the torso's absolute angle and rate, torques and the
    swing-tip height during one step; `note` is added to the title (e.g. how the trajectory
    was obtained). q1..q4 are relative angles (a link against the next); q5, the torso's angle
    from vertical, is absolute, so it has panels of its own."""
    tr = step_trajectory(log, step, dynamics)
    t, x, u = tr["t"], tr["x"], tr["u"]
    fig, axes = plt.subplots(3, 2, figsize=(12, 10), sharex=True, gridspec_kw={"height_ratios": [3, 1.6, 3]})
    ax = axes[0, 0]
    for i in range(4):
        ax.plot(t, x[:, i] * DEG, color=COLOURS[i], label=ANGLE_LABELS[i])
    ax.set_ylabel("Relative angles (deg)")
    ax = axes[0, 1]
    for i in range(4):
        ax.plot(t, x[:, 5 + i] * DEG, color=COLOURS[i], label=RATE_LABELS[i])
    ax.set_ylabel("Relative velocities (deg/s)")
    axes[1, 0].plot(t, x[:, 4] * DEG, color=COLOURS[4], label="q5 (torso from vertical)")
    axes[1, 0].set_ylabel("Torso angle (deg)")
    axes[1, 1].plot(t, x[:, 9] * DEG, color=COLOURS[4], label="q̇5 (torso)")
    axes[1, 1].set_ylabel("Torso rate (deg/s)")
    ax = axes[2, 0]
    for i in range(4):
        ax.plot(t, u[:, i], color=COLOURS[i], label=TORQUE_LABELS[i])
    ax.set_ylabel("Controller output (N m)")
    ax = axes[2, 1]
    ax.plot(t, tr["tip_z"], color="tab:blue", label="swing tip height")
    ax.plot(t, tr["ground_z"], color="saddlebrown", label="ground height (under the tip)")
    ax.plot(t, tr["clearance"], color="tab:green", ls="--", label="clearance (tip − ground)")
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.set_ylabel("Heights (m)")
    spans = {(0, 0): MIN_SPAN_DEG, (0, 1): MIN_SPAN_DEG_S, (1, 0): MIN_SPAN_DEG, (1, 1): MIN_SPAN_DEG_S}
    for (r, c), ax in np.ndenumerate(axes):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="best")
        legible(ax, y_span=spans.get((r, c)))
    for ax in axes[-1]:
        ax.set_xlabel("Time (s)")
    who = f", controller {tr['controller']}" if tr["controller"] is not None else ""
    fig.suptitle(f"A typical step (step {tr['step']}{who}), cf. Saglam & Byl 2013 Fig. 3"
                 + (f"\n{note}" if note else ""))
    fig.tight_layout()
    return _save(fig, path)


def legible(ax, x_span: float | None = None, y_span: float | None = None):
    """Plain tick labels on both axes of `ax` (no offset or scientific notation), at most
    `MAX_TICKS` of them; an axis given a span shows at least that range, centred on its data
    (a constant or near-constant series would otherwise autoscale to its noise)."""
    from matplotlib.ticker import MaxNLocator, ScalarFormatter
    for axis, span, get, put in ((ax.xaxis, x_span, ax.get_xlim, ax.set_xlim),
                                 (ax.yaxis, y_span, ax.get_ylim, ax.set_ylim)):
        formatter = ScalarFormatter(useOffset=False)
        formatter.set_scientific(False)
        axis.set_major_formatter(formatter)
        axis.set_major_locator(MaxNLocator(nbins=MAX_TICKS - 1, steps=[1, 2, 2.5, 5, 10]))
        if span is not None:
            lo, hi = get()
            if hi - lo < span:
                mid = (lo + hi) / 2
                put(mid - span / 2, mid + span / 2)


def fig4(states, controllers, path) -> Path:
    """Fig. 4: the Poincaré section of pre-impact states, one panel per coordinate.

    Top row: q2..q5 (deg) against q1 (deg); bottom row: q̇2..q̇5 (deg/s) against q̇1 (deg/s);
    each panel has its own y-scale. Colour and marker name the controller that took the step
    ending in each state (`CONTROLLER_STYLES`). states: (N, 10) pre-impact [q; q̇] in rad,
    rad/s; controllers: N controller ids (or one id for all).
    """
    X = np.asarray(states, dtype=float).reshape(-1, 10)
    if len(X) == 0:
        raise UserError("fig4 needs at least one pre-impact state")
    c = np.broadcast_to(np.asarray(controllers), (len(X),))
    Xd = X * DEG
    styles = _controller_styles(sorted(set(c.tolist())))
    fig, axes = plt.subplots(2, 4, figsize=(15, 7))
    for row, (xi, names, unit) in enumerate(((0, ANGLE_LABELS, "deg"), (5, RATE_LABELS, "deg/s"))):
        for col, ax in enumerate(axes[row]):
            j = xi + col + 1
            for cid, (marker, colour) in styles.items():
                sel = c == cid
                ax.scatter(Xd[sel, xi], Xd[sel, j], s=14, marker=marker, color=colour, linewidths=0.9,
                           alpha=0.8, label=f"controller {cid} (n={int(np.sum(sel))})")
            ax.set(xlabel=f"{names[0]} ({unit})", ylabel=f"{names[col + 1]} ({unit})")
            ax.grid(True, alpha=0.3)
            span = MIN_SPAN_DEG if row == 0 else MIN_SPAN_DEG_S
            legible(ax, span, span)
    axes[0, 0].legend(fontsize=8, loc="best")
    fig.suptitle(f"Poincaré section: {len(X)} pre-impact states, cf. Saglam & Byl 2013 Fig. 4")
    fig.tight_layout()
    return _save(fig, path)


def _controller_styles(ids) -> dict:
    """{controller id: (marker, colour)}: `CONTROLLER_STYLES`, then fallbacks for other ids."""
    return {cid: CONTROLLER_STYLES.get(cid, (_FALLBACK_MARKERS[k % len(_FALLBACK_MARKERS)],
                                             COLOURS[k % len(COLOURS)]))
            for k, cid in enumerate(ids)}


def write_walk_plots(log, directory, step_log=None, note: str = "") -> list[Path]:
    """fig3.png (a middle step) and fig4.png (the walk's pre-impact states) in `directory`.

    Fig. 3 is drawn from `step_log` when given (a log with the trajectory of one of the walk's
    steps, e.g. `sim.resimulate.resimulate_step` of a fast walk; `note` goes into its title),
    else from `log` (recorded with ``WalkerOptions(record_trajectory=True)``).
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    if not log.steps:
        raise UserError("the walk has no completed step to plot")
    return [fig3(log if step_log is None else step_log, directory / "fig3.png", note=note),
            walk_fig4(log, directory / "fig4.png")]


def walk_fig4(log, path) -> Path:
    """Fig. 4 of a walk: the pre-impact states of its completed steps, marked by controller."""
    steps = log.steps
    return fig4(np.array([r.x_pre for r in steps]), np.array([r.controller for r in steps]), path)


def _save(fig, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
