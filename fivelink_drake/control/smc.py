"""The computed-torque sliding-mode controller as a Drake `LeafSystem` (eqs. 4–10).

Input ports:
  ``state`` (10): x = [q; q̇] in the paper's coordinates (rad, rad/s);
  ``mode`` (2): [controller id, q4 reference phase] — the phase is 0 before the controller's
  q4_switch condition (default: while the swing leg is behind, q2 < q1, q4_ref1) and 1 after
  (q4_ref2). It is a latched mode of the hybrid system (`sim.hybrid`), switched by a witness
  function, so the law never chatters on the switching surface.
Output port:
  ``torque`` (4): u = [u1..u4] (N m) on q1..q4, eq. 4 with v from eq. 9, each clipped to
  [-torque_limit, torque_limit] when the controller has a limit (`ControllerParams`).

D and C q̇ + G come from the pinned MultibodyPlant (`model.dynamics.SwingDynamics`).
"""
from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from ..errors import UserError
from ..model.dynamics import SwingDynamics
from .law import computed_torque, saturate, sliding_mode_v


class SlidingModeController(LeafSystem):
    def __init__(self, controllers, dynamics: SwingDynamics | None = None):
        super().__init__()
        self.controllers = dict(controllers)  # {id: ControllerParams}
        self.dynamics = dynamics if dynamics is not None else SwingDynamics()
        self.state_port = self.DeclareVectorInputPort("state", 10)
        self.mode_port = self.DeclareVectorInputPort("mode", 2)
        self.DeclareVectorOutputPort("torque", BasicVector(4), self._calc_torque)

    def params(self, cid):
        cid = int(round(cid))
        if cid not in self.controllers:
            raise UserError(f"unknown controller {cid!r}: choose one of {sorted(self.controllers)}")
        return self.controllers[cid]

    def torque(self, x, cid, phase) -> np.ndarray:
        q, qd = np.asarray(x[:5]), np.asarray(x[5:])
        params = self.params(cid)
        v = sliding_mode_v(params, int(round(phase)), q, qd)
        D, H = self.dynamics.mass_matrix_and_bias(q, qd)
        return saturate(params, computed_torque(D, H, self.dynamics.B, v))

    def _calc_torque(self, context, output):
        x = self.state_port.Eval(context)
        cid, phase = self.mode_port.Eval(context)
        output.SetFromVector(self.torque(x, cid, phase))
