"""Numba kernels of the walker's step map (no pydrake here): a facade over the modules of `fast`.

Each concern has its module, and this one re-exports the names the rest of the project uses:

* `fast.dynamics`: D(q), H(q, q̇), point kinematics, the parameter layouts P and K;
* `fast.control_law`: the sliding-mode law of eqs. 7–10 and its decoupled (e, σ) outputs;
* `fast.closed_loop`: ẋ of the closed loop, torques and ground reaction, the zero dynamics;
* `fast.guards`: the ground and the guards (touchdown, arming, phase, failures);
* `fast.impact`: the impact and relabeling (eq. 3);
* `fast.integrate`: RK4, the multirate scheme, event location;
* `fast.step`: one step of the Poincaré map and the parallel batch driver.
"""
from __future__ import annotations

from .closed_loop import (closed_loop, closed_loop_aux, closed_loop_rhs, closed_loop_sat, closed_loop_sat_aux,
                          closed_loop_sat_rhs, pin_momentum, zero_dynamics)
from .control_law import (CP_SWITCH, CP_TLIM, NCP, NCP_BASE, SWITCH_FOOT_PASSES, SWITCH_Q2_LT_Q1, q4_switch,
                          signed_power, sliding_acceleration, torque_limit)
from .dynamics import (ABS, K_A, K_B, K_G, K_LF, K_LT, K_LTIP, K_MTOT, NK, NP, bias, body_coefficients,
                       mass_matrix, model_constants, phi_dynamics, point_bias_accelerations, point_coefficients,
                       point_jacobians, point_velocities, points)
from .guards import (G_ARM, G_HIP, G_PHASE, G_SKNEE, G_TOP, G_TOUCH, G_WKNEE, NG, ground_offset, ground_slope,
                     guards, guards_h, swing_foot_x)
from .impact import impact, impact_alloc
from .integrate import EVENT_TOL, METHODS, MULTIRATE, RK4, RK4_SAT, advance, multirate, rk4, rk4_sat
from .step import (D_DUR, D_IMPR, D_LEN, D_LIFT, D_MINFN, D_PEAK, D_RATIO, D_SCUFF, D_COT, DIAG_NAMES, FAILURE_NAMES,
                   HIP, INVALID_STATE, MAX_STEP_TIME, NDIAG, NON_FINITE, OK, STANCE_KNEE, SWING_KNEE, TIMEOUT,
                   SAT_H, SAT_MARGIN, TORSO_TOP, step_batch, step_one, swing_step)

__all__ = [name for name in dir() if not name.startswith("_") and name != "annotations"]
