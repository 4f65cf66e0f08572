"""The nominal level step of a designed (or any) controller, as docs/design.md's table gives it.

Peak commanded torque, peak stance-foot |Ft/Fn| during the step and of the impact impulse, the
deepest swing-foot penetration before touchdown is armed (0: never below the ground), step
length, speed (`objective.nominal_check`, compiled map, torque limit lifted so the torques are
the commanded ones), and the mechanical cost of transport of that step,

    CoT = ∫ Σ_i |u_i q̇_i| dt / (m g d)     (i = the four actuated joints q1..q4, m the total mass,
                                             d the step length)

integrated (trapezoid) over the Drake walker's samples of one step from the nominal state, walked
without the torque limit and without the optional failures (so the paper's controllers, which
break the limits, still have a step to measure).
"""
from __future__ import annotations

import numpy as np


def cost_of_transport(cset, cid: int, x0, model) -> float:
    """CoT of one Drake-walker step of controller `cid` of `cset` from pre-impact x0 on level ground."""
    from ...sim.walker import Walker, WalkerOptions
    from .objective import unsaturated
    free = unsaturated(model)  # the step walked to its touchdown
    log = Walker(controllers=cset.by_id(), options=WalkerOptions(record_trajectory=True), model=free).walk(x0, 1, cid)
    t = np.array([s[0] for s in log.samples])
    x = np.array([s[1] for s in log.samples])
    u = np.array([s[5] for s in log.samples])
    power = np.abs(u[:, :4] * x[:, 5:9]).sum(axis=1)
    work = float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(t)))
    p = free.parameters()
    mass = p.m_torso + 2 * (p.m_femur + p.m_tip)
    return work / (mass * p.g * log.records[0].diagnostics.length)


def nominal_row(cset, name: str, model, margin: float = 0.0) -> dict:
    """{name, admissible, reason, peak_torque (N m), friction (max of step and impact |Ft/Fn|),
    scuff_depth (m), step_length (m), speed (m/s), cot} of controller `name` of `cset` under `model`."""
    from .objective import nominal_check
    from .space import flat_values
    i = cset.names.index(name)
    p = cset.params[i]
    entry = {k: v for k, v in flat_values(cset.references[i], {"tau": p.tau, "k": p.k, "alpha": p.alpha}).items()}
    c = nominal_check(entry, name, model, margin)
    row = {"name": name, "admissible": c["violation"] == 0.0, "reason": c["reason"]}
    if c["diagnostics"] is not None:
        d = c["diagnostics"]
        from .space import candidate_set
        one = candidate_set(entry, name, model)
        row.update(peak_torque=d["peak_torque"], friction=max(d["max_friction_ratio"], d["impulse_ratio"]),
                   scuff_depth=d["scuff_depth"], step_length=d["step_length"], speed=d["speed"],
                   cot=cost_of_transport(one, 1, c["x"], model))
    return row
