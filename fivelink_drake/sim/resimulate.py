"""One step of a walk walked again on the Drake walker, with its continuous trajectory.

The compiled walker (`fast.walker.FastWalker`) keeps only the pre-impact states; Fig. 3 needs
one step's trajectory. `resimulate_step(log, x0, terrain, step)` walks step k of `log` (a
`WalkLog` of either engine) once more on a `Walker` that records its trajectory: from the
pre-impact state that starts the step (x0 for k = 0, else record k-1's ``x_pre``; the impact at
that state starts the step), with the step's controller, on the step's ground
``terrain.ground_for_step(k, stance foot)`` moved into the stance foot's frame (the Drake walk
starts with its stance foot at the origin). The result is put back into the walk's frame: its
record and samples carry the index k, the world stance foot, the walk's time (s, record k-1's
``t_end`` added) and the world ground, so `plots.figures.fig3` draws it as it would draw step k
of a Drake walk. One step at the default accuracy takes about a second or two.
"""
from __future__ import annotations

import dataclasses

from ..model.terrain import Ground, Terrain, ramp
from ..records import WalkLog, check_state

_OTHER_LEG = {"a": "b", "b": "a"}


def middle_step(log: WalkLog) -> int:
    """The index of the middle completed step of `log` (the step Fig. 3 shows by default)."""
    done = log.steps
    if not done:
        raise ValueError("the walk has no completed step to plot")
    return done[len(done) // 2].index


def resimulate_step(log: WalkLog, x0, terrain: Terrain, step: int | None = None, walker=None) -> WalkLog:
    """A one-step `WalkLog` with trajectory samples of step `step` (default `middle_step`) of
    `log`, walked from x0 (rad, rad/s, the walk's start) on `terrain`; `walker`: a `Walker`
    recording trajectories (default: a new one at the default accuracy)."""
    k = middle_step(log) if step is None else int(step)
    by_index = {r.index: r for r in log.records}
    if k not in by_index or (k > 0 and by_index.get(k - 1) is None):
        raise ValueError(f"step {k} is not in the walk (steps 0..{len(log.records) - 1})")
    before = by_index.get(k - 1)
    start = check_state(x0) if k == 0 else before.x_pre
    t0 = 0.0 if k == 0 else before.t_end
    rec = by_index[k]
    if walker is None:
        from .walker import Walker, WalkerOptions
        walker = Walker(options=WalkerOptions(record_trajectory=True))
    if not walker.options.record_trajectory:
        raise ValueError("resimulate_step needs a Walker with WalkerOptions(record_trajectory=True)")
    ground = terrain.ground_for_step(k, rec.foot)
    local = walker.walk(start, 1, rec.controller, _FootFrame(ground, rec.foot))
    return _in_walk_frame(local, k, rec.foot, t0, ground)


class _FootFrame(Terrain):
    """The ground of one step, in the frame whose origin is the step's stance foot."""

    def __init__(self, ground: Ground, foot):
        fx, fz = float(foot[0]), float(foot[1])
        if ground.is_ramp:
            ax, az = ground.anchor
            self.ground = ramp(ground.slope_deg, (ax - fx, az - fz))
        else:
            self.ground = Ground(lambda x: ground.height(x + fx) - fz, lambda x: ground.slope(x + fx),
                                 ground.slope_deg)

    def ground_for_step(self, step, stance_foot) -> Ground:
        return self.ground


def _in_walk_frame(local: WalkLog, k: int, foot, t0: float, ground: Ground) -> WalkLog:
    """`local` (a one-step walk from the origin at time 0) as step k of the walk."""
    fx, fz = float(foot[0]), float(foot[1])

    def shift(p):
        return (fx + p[0], fz + p[1])

    out = WalkLog(failure=local.failure, record_trajectory=True)
    out.records = [dataclasses.replace(r, index=r.index + k, foot=shift(r.foot), t_end=t0 + r.t_end)
                   for r in local.records]
    out.samples = [(t0 + t, x, k, shift(f), leg if k % 2 == 0 else _OTHER_LEG[leg], u, ground)
                   for t, x, step, f, leg, u, _ in local.samples if step == 0]
    return out
