"""`FastStepMap`: the compiled, batched one-step (Poincaré) map of the walker.

Same semantics as `sim.walker.Walker.step` (impact at the pre-impact state, relabeling, one
swing phase on the ramp of the given slope through the new stance foot, stopped at the next
touchdown; phase latch of eq. 10, touchdown armed once the swing foot passes the stance foot,
failures when a knee, the hip or the torso top reaches the ground, a 3 s timeout), with the
physics in `fast.kernels` (numba, no pydrake) and the numbers read at construction from the
URDF plant (`model.urdf.parameters_from_plant`) and the controller dataclasses
(`ControllerParams.as_array`). The ground may also carry a sum of sines in world x (eq. 11's
terrain; `step_batch`'s foot_world, sine_terms, ground_z), which is what `fast.walker.FastWalker`
uses to walk the height-field terrains; ramp rows run the unchanged ramp-only arithmetic.

Integration (measured, see `scripts/bench.py`; the methods are in `fast.integrate`). Default
`method="multirate"` with macro step h = `DEFAULT_STEPS["multirate"]`: the computed torque
decouples the controlled outputs exactly (q̈c = v, each v_i a function of its own (e_i, σ_i)),
so each output's planar ODE ė = σ - e/τ, σ̇ = -k|σ|^(2α-1) sign σ + ė/τ is integrated apart
(`fast.outputs`: L-stable SDIRK4 sub-steps of h/2, each stage solved in closed form, and steps
in √time around every zero of σ, where v has a |t - t0|^(1/2) branch point), and only the zero
dynamics (q1 and the angular momentum about the stance pin, whose rate g Σ b_j sin φ_j depends
on q alone) by classical RK4 with step h, reading qc, q̇c at h/2 and h. Every guard is checked
after each macro step, a crossing located by the Illinois method on the re-integrated step
(bracket ≤ 1e-10 s; the first trials from a cubic Hermite interpolant) and the integration cut
and restarted at every event (arming, the q4-reference switch of eq. 10, touchdown, failures).
`method="rk4"` keeps the previous fixed-step classical RK4 on the full closed loop (default
h = 5e-4 s), which chatters on the sliding surfaces (the law's stiffness k/(2√|σ|) exceeds
RK4's stability bound there), so its error falls roughly as h², erratically.

Measured against `reference_step` (scipy DOP853, rtol = atol = 1e-12, the same right-hand side
and the same events, each segment restarted at an event) on 24 pre-impact states from walks,
random controllers, slopes uniform -10…10 (all outcomes agreed); the evaluation counts are of
the robot's terms (`closed_loop`, or the zero dynamics' for multirate; the outputs' scalar
stages are not counted: 10 closed-form stages per output and macro step, more near zeros of σ):

    method      h (s)    max |Δq| (deg)   max |Δq̇| (deg/s)   RHS evals/step (mixed)
    multirate   4e-3     2.0e-05          4.2e-04             ~980
    multirate   6e-3     1.9e-04          4.3e-03             ~680   (the default)
    multirate   8e-3     2.1e-04          4.5e-03             ~530
    rk4         5e-4     8.4e-04          1.5e-02             ~4900  (the previous default)
    rk4         1e-3     5.2e-04          1.1e-02             ~2500

The default h = 6e-3 keeps the largest rate error 4.6× under the 2e-2 °/s target (and
against RK4 at h = 2.5e-5 on 300 rows: 3.3e-4°, 2.8e-3 °/s, all outcomes agreed) and the
diagnostics' sampling fine enough (peak torques within 2 % of the Drake walker's); 8e-3 is
as accurate at the end of a step but samples the diagnostics too coarsely. The error is
dominated by the zero dynamics' RK4, whose input q̇c has a |t - t0|^(3/2) term at every zero
of σ (doubling the outputs' sub-steps changes the end-of-step error by < 10 %). Events are
located to 1e-10 s on the discrete solution. Speed: see `make bench` and the README.

Failure codes (`FAILURE_NAMES[code]`): 0 ok, 1 stance_knee, 2 swing_knee, 3 hip, 4 torso_top,
5 timeout, 6 non_finite (the integration blew up), 7 invalid_state (a non-finite input row).

Controller options (`ControllerParams.q4_switch`, `torque_limit`; defaults bit-identical to the
map before they existed): the q4 switch at the swing foot passing the stance foot runs the same
integrators; a finite torque limit re-runs every step whose sampled torque comes within 5 % of
it with RK4 on the saturated closed loop at h = 5e-4 s (accuracy and cost: `fast.step`'s
docstring), so such rows cost about what `method="rk4"` does.

Diagnostics are sampled at the post-impact state, after every (macro) step, and on both sides
of every event (Drake's walker samples after every error-controlled step), so peak torques,
friction ratios and the scuff depth agree with the Drake walker's to the sampling resolution,
not to 1e-10.
"""
from __future__ import annotations

import math
import time

import numpy as np

from ..errors import UserError
from ..control.params import ControllerParams
from ..model.terrain import MAX_SLOPE_DEG
from .. import records
from ..records import BatchResult, StepRecord, check_state  # noqa: F401 - BatchResult re-exported
from . import kernels as kn
from .failures import apply_failure_set, has_rules
from .settings import DEFAULT_H, DEFAULT_METHOD, DEFAULT_STEPS, KERNEL_VERSION  # noqa: F401 - re-exported

FAILURE_NAMES = records.FAILURE_NAMES  # every code's name: one table (the map's own are codes 0-7)
FAILURE_CODES = {name: code for code, name in enumerate(FAILURE_NAMES)}
METHODS = kn.METHODS
_NO_TERMS = np.zeros((0, 2))


class FastStepMap:
    """The compiled step map. ``step_batch(X, controllers, slopes_deg)`` runs N rows in parallel.

    model: a model file's name, path or `model.spec.ModelSpec` (default: the literal model,
    models/literal.toml): its Table I (`ModelSpec.parameters`, no plant and no pydrake), its
    controllers, and its failure set, which `step_batch` applies to every row
    (`apply_failures`); controllers: a `ControllerSet` or {id: ControllerParams} (default: the
    model's own, `control.sets.as_params`); params: a
    `ModelParameters` instead of the model's Table I; method: the integrator,
    "multirate" or "rk4" (`METHODS`, module docstring; default `DEFAULT_METHOD`); h: its step (s),
    a float or {id: float} (default `DEFAULT_STEPS[method]`).
    """

    def __init__(self, controllers=None, params=None, h=None, method=None, model=None):
        from ..control.sets import as_params
        from ..model.spec import load_model
        self.model = load_model(model)
        self.failures, self.mu_s = self.model.failures, float(self.model.mu_s)
        if params is None:
            params = self.model.parameters()
        controllers = as_params(controllers, self.model)
        self.method = DEFAULT_METHOD if method is None else method
        if self.method not in METHODS:
            raise UserError(f"unknown method {self.method!r}: choose among {METHODS}")
        self.method_code = METHODS.index(self.method)
        if h is None:
            h = DEFAULT_STEPS[self.method]
        self.params = params
        self.P = np.ascontiguousarray(params.as_array(), dtype=np.float64)
        if self.P.shape != (kn.NP,):
            raise ValueError(f"model parameters must have {kn.NP} entries, got {self.P.shape}")
        self.K = kn.model_constants(self.P)
        self.controllers = dict(controllers)
        if not self.controllers:
            raise UserError("FastStepMap needs at least one controller")
        self.ids = sorted(self.controllers)
        for cid in self.ids:
            if not isinstance(self.controllers[cid], ControllerParams):
                raise UserError(f"controller {cid!r} must be a ControllerParams")
        self.CP = np.ascontiguousarray([self.controllers[c].as_array() for c in self.ids], dtype=np.float64)
        hs = h if isinstance(h, dict) else {c: h for c in self.ids}
        self.h = np.array([float(hs[c]) for c in self.ids])
        if not np.all((self.h > 0) & (self.h <= 0.01)):
            raise UserError(f"step h must lie in (0, 0.01] s, got {self.h}")
        self._row = {c: i for i, c in enumerate(self.ids)}

    # --- validation ---------------------------------------------------------------------------
    def validate(self, X, controllers, slopes_deg):
        """Checked (X, controller row indices, slopes, controller ids); ValueError naming the problem."""
        try:
            X = np.asarray(X, dtype=np.float64)
        except (TypeError, ValueError):
            raise UserError("states must be a numeric (N, 10) array") from None
        if X.ndim != 2 or X.shape[1] != 10:
            raise UserError(f"states must have shape (N, 10) [q1..q5, q̇1..q̇5] in rad, rad/s; got {X.shape}")
        n = X.shape[0]
        c = np.asarray(controllers)
        if c.ndim == 0:
            c = np.full(n, c.item())
        if c.shape != (n,):
            raise UserError(f"controllers must have shape ({n},), got {c.shape}")
        try:
            cf = c.astype(np.float64)
        except (TypeError, ValueError):
            raise UserError(f"controller ids must be integers among {self.ids}") from None
        bad = ~np.isin(cf, self.ids) | (c.dtype == bool)
        if np.any(bad):
            raise UserError(f"unknown controller id(s) {sorted(set(c[bad].tolist()))!r}: choose among {self.ids}")
        cidx = np.array([self._row[int(v)] for v in cf], dtype=np.int64) if n else np.zeros(0, np.int64)
        s = np.asarray(slopes_deg, dtype=np.float64)
        if s.ndim == 0:
            s = np.full(n, float(s))
        if s.shape != (n,):
            raise UserError(f"slopes_deg must have shape ({n},), got {s.shape}")
        bad = ~np.isfinite(s) | (np.abs(s) >= MAX_SLOPE_DEG)
        if np.any(bad):
            raise UserError(f"slope(s) {s[bad][:5].tolist()} deg (rows {np.flatnonzero(bad)[:5].tolist()}) "
                             f"are outside the supported range (-{MAX_SLOPE_DEG}, {MAX_SLOPE_DEG})")
        return np.ascontiguousarray(X), cidx, np.ascontiguousarray(s), cf.astype(np.int64)

    def _validate_ground(self, n, foot_world, sine_terms, ground_z):
        """(GX (n,), GC (n,), ST (K, 2)) for the kernel (module docstring of `fast.kernels`)."""
        if sine_terms is None:
            ST = _NO_TERMS
        else:
            try:
                ST = np.asarray(sine_terms, dtype=np.float64)
            except (TypeError, ValueError):
                raise UserError("sine_terms must be a numeric (K, 2) array of (amplitude m, wavenumber rad/m)") from None
            if ST.size == 0:
                ST = _NO_TERMS
            if ST.ndim != 2 or ST.shape[1] != 2:
                raise UserError(f"sine_terms must have shape (K, 2) [(amplitude m, wavenumber rad/m)], got {ST.shape}")
            if not np.all(np.isfinite(ST)):
                raise UserError("sine_terms must be finite")
            ST = np.ascontiguousarray(ST)
        if foot_world is None:
            F = np.zeros((n, 2))
        else:
            try:
                F = np.asarray(foot_world, dtype=np.float64)
            except (TypeError, ValueError):
                raise UserError("foot_world must be a numeric (N, 2) array") from None
            if F.shape == (2,):
                F = np.broadcast_to(F, (n, 2))
            if F.shape != (n, 2):
                raise UserError(f"foot_world must have shape ({n}, 2) [stance foot world x, z in m], got {F.shape}")
            if not np.all(np.isfinite(F)):
                raise UserError("foot_world must be finite")
        GX = np.ascontiguousarray(F[:, 0], dtype=np.float64)
        if ground_z is None:
            # the ground passes through the stance foot
            GC = (ST[:, 0][None, :] * np.sin(ST[:, 1][None, :] * GX[:, None])).sum(1) if len(ST) else np.zeros(n)
        else:
            z = np.asarray(ground_z, dtype=np.float64)
            if z.ndim == 0:
                z = np.full(n, float(z))
            if z.shape != (n,):
                raise UserError(f"ground_z must have shape ({n},), got {z.shape}")
            if not np.all(np.isfinite(z)):
                raise UserError("ground_z must be finite")
            GC = F[:, 1] - z
        return GX, np.ascontiguousarray(GC, dtype=np.float64), ST

    # --- the map ------------------------------------------------------------------------------
    def step_batch(self, X, controllers, slopes_deg, *, check_liftoff=None, foot_world=None, sine_terms=None,
                   ground_z=None) -> BatchResult:
        """N steps in parallel. Row r's ground (world x, z) is

            h(x) = ground_z[r] + tan(slopes_deg[r]) (x - foot_world[r, 0]) + Σ_j a_j sin(w_j x)

        with the stance foot at foot_world[r] (N, 2) (default (0, 0)) and sine_terms (K, 2)
        = [(a_j m, w_j rad/m)] shared by all rows (default none: eq. 11 is
        `model.terrain.SINE_TERMS`). ground_z (N,) defaults to the value that puts the stance
        foot on the ground (foot z - Σ a_j sin(w_j x_foot)), i.e. a ramp through the stance
        foot; eq. 11's terrain itself is slope 0, ground_z 0. Clearances (touchdown, failures,
        scuff) are heights over h; the diagnostics' ground frame is h's at the stance foot.
        Without sine terms and with the default ground_z the result does not depend on
        foot_world and is bit-identical to the plain ramp map. The model's failure set is
        applied to the rows (`apply_failures`, check_liftoff as there).
        """
        X, cidx, s, cids = self.validate(X, controllers, slopes_deg)
        n = X.shape[0]
        GX, GC, ST = self._validate_ground(n, foot_world, sine_terms, ground_z)
        x_next = np.empty((n, 10)); x_end = np.empty((n, 10))
        diag = np.empty((n, kn.NDIAG)); codes = np.empty(n, np.int64); counts = np.zeros((n, 2))
        if n:
            kn.step_batch(X, self.K, self.CP, cidx, s, GX, GC, ST, self.h, self.method_code, x_next, x_end, diag, codes, counts)
        return self.apply_failures(BatchResult.from_vectors(x_next, x_end, codes, diag, counts[:, 0], cids, s),
                                   check_liftoff)

    def apply_failures(self, r: BatchResult, check_liftoff=None) -> BatchResult:
        """`r` (in place) with the model's failure set applied to its codes and x_next
        (`fast.failures.apply_failure_set`, the one implementation both engines' batches and the
        fast walker use). check_liftoff: the lift-off checks (no_liftoff, stance_liftoff) on or
        off; None: the failure set's ``liftoff``."""
        liftoff = bool(self.failures.liftoff if check_liftoff is None else check_liftoff)
        if has_rules(self.failures, liftoff):
            r.codes = apply_failure_set(vars(r), self.failures, liftoff, self.mu_s)
            r.x_next = np.where(r.ok[:, None], r.x_next, np.nan)
        return r

    def step(self, x_pre, controller: int, slope_deg: float, index: int = 0, *, foot_world=(0.0, 0.0),
             sine_terms=None, ground_z=None, check_liftoff=None) -> StepRecord:
        """One step, as a `StepRecord` like `Walker.step` (stance foot at foot_world, default the
        origin; ground and failure set as in `step_batch`)."""
        x = check_state(x_pre)
        r = self.step_batch(x[None], [controller], [slope_deg], foot_world=np.asarray(foot_world, float)[None],
                            sine_terms=sine_terms, ground_z=None if ground_z is None else [ground_z],
                            check_liftoff=check_liftoff)
        code = int(r.codes[0])
        failure = None if code == 0 else r.failure_names[0]
        return StepRecord(index=index, controller=int(controller), slope_deg=float(slope_deg),
                          x_pre=None if failure else r.x_next[0].copy(), failure=failure,
                          x_end=r.x_end[0].copy(), t_end=float(r.duration[0]),
                          foot=(float(foot_world[0]), float(foot_world[1])), diagnostics=r.diagnostics(0))

    def walk(self, x0, controllers, slopes_deg):
        """Iterate the map along given per-step controllers and slopes; stops at a failure.

        Returns (states (k+1, 10) starting with x0, codes of the k steps taken)."""
        x = check_state(x0)
        states, codes = [x], []
        for c, s in zip(controllers, slopes_deg):
            r = self.step_batch(x[None], [c], [s])
            codes.append(int(r.codes[0]))
            if r.codes[0]:
                break
            x = r.x_next[0]
            states.append(x)
        return np.array(states), codes


def walk_rows(n: int, fast: "FastStepMap | None" = None, seed: int = 0, sigma_deg: float = 3.0,
              walkers: int = 64, slopes=None, nominal=None):
    """n (state, controller, slope) rows from real walks of the fast map.

    `walkers` walkers start from the nominal states (`nominal_state`, or the given
    {id: state}); each step a walker takes a uniformly random controller and a slope from
    N(0, sigma_deg) (or a random entry of `slopes`); every (pre-impact state, controller,
    slope) it is fed is a row, a walker that fell restarts from a nominal state.
    Returns (X (n, 10) rad, controllers (n,), slopes_deg (n,)).
    """
    fast = fast if fast is not None else FastStepMap()
    rng = np.random.default_rng(seed)
    ids = np.array(fast.ids)
    if nominal is None:
        from ..nominal import nominal_state
        nominal = {c: nominal_state(c, fast.step, fast.controllers) for c in fast.ids}
    starts = np.array([nominal[c] for c in fast.ids])
    X = starts[rng.integers(len(ids), size=walkers)]
    rows_x, rows_c, rows_s = [], [], []
    while sum(len(r) for r in rows_x) < n:
        c = ids[rng.integers(len(ids), size=walkers)]
        if slopes is None:
            s = np.clip(rng.normal(0.0, sigma_deg, walkers), -10.0, 10.0)
        else:
            s = np.asarray(slopes, float)[rng.integers(len(slopes), size=walkers)]
        r = fast.step_batch(X, c, s)
        rows_x.append(X.copy()); rows_c.append(c); rows_s.append(s)
        fell = r.codes != 0
        X = np.where(fell[:, None], starts[rng.integers(len(ids), size=walkers)], r.x_next)
    return (np.concatenate(rows_x)[:n], np.concatenate(rows_c)[:n], np.concatenate(rows_s)[:n])


# --- tight reference (scipy) --------------------------------------------------------------------
def reference_step(x_pre, cp: np.ndarray, slope_deg: float, K: np.ndarray, rtol: float = 1e-12,
                   atol: float = 1e-12, gx: float = 0.0, gc0: float = 0.0, sine_terms=None):
    """The same step with scipy's DOP853 on the same right-hand side and events (a reference
    for the integrator only, slow). Ground: the kernel's (gx, gc0, sine_terms), see
    `fast.kernels`; default the ramp through the stance foot. The controller options in cp are
    honoured: the q4_switch rule (with "swing_foot_passes" the phase latches at the arming
    event) and a finite torque_limit (the saturated closed loop `closed_loop_sat` throughout,
    no unsaturated first pass). Returns (code, x_end (10,), duration)."""
    ST = _NO_TERMS if sine_terms is None else np.ascontiguousarray(sine_terms, dtype=np.float64).reshape(-1, 2)
    from scipy.integrate import solve_ivp

    x = np.asarray(x_pre, float)
    if not np.all(np.isfinite(x)):
        return kn.INVALID_STATE, np.full(10, np.nan), math.nan
    tan_s = math.tan(math.radians(slope_deg))
    xp, _, _ = kn.impact_alloc(K, x)
    x = xp
    cp = np.ascontiguousarray(cp, dtype=np.float64)
    foot_switch = kn.q4_switch(cp) == kn.SWITCH_FOOT_PASSES
    rhs = kn.closed_loop_sat_rhs if kn.torque_limit(cp) < math.inf else kn.closed_loop_rhs
    if foot_switch:
        phase = 1 if kn.swing_foot_x(x, K) >= 0 else 0
    else:
        phase = 1 if x[1] >= x[0] else 0
    armed = kn.swing_foot_x(x, K) > 0
    t = 0.0
    gv = np.empty(kn.NG)
    codes = {kn.G_TOUCH: kn.OK, kn.G_SKNEE: kn.STANCE_KNEE, kn.G_WKNEE: kn.SWING_KNEE, kn.G_HIP: kn.HIP,
             kn.G_TOP: kn.TORSO_TOP}
    while True:
        active = [g for g in range(kn.NG) if not ((g == kn.G_ARM and armed)
                                                  or (g == kn.G_PHASE and (phase or foot_switch))
                                                  or (g == kn.G_TOUCH and not armed))]

        def make(g, ph=phase, ar=armed):
            def ev(_t, y):
                kn.guards_h(y, K, tan_s, float(gx), float(gc0), ST, ph, ar, gv)
                return gv[g]
            ev.terminal, ev.direction = True, -1
            return ev
        events = [make(g) for g in active]
        sol = solve_ivp(lambda _t, y, ph=phase: rhs(y, K, cp, ph), (t, kn.MAX_STEP_TIME), x,
                        method="DOP853", rtol=rtol, atol=atol, events=events)
        if not np.all(np.isfinite(sol.y[:, -1])):
            return kn.NON_FINITE, sol.y[:, -1], sol.t[-1]
        if sol.status != 1:
            return kn.TIMEOUT, sol.y[:, -1], sol.t[-1]
        times = [(te[0], i) for i, te in enumerate(sol.t_events) if len(te)]
        te, i = min(times)
        g = active[i]
        x, t = sol.y_events[i][0], te
        if g == kn.G_ARM:
            armed = True
            phase = 1 if foot_switch else phase
        elif g == kn.G_PHASE:
            phase = 1
        else:
            return codes[g], x, t


def timed(fn, *args, repeat=1):
    t0 = time.perf_counter()
    for _ in range(repeat):
        out = fn(*args)
    return out, (time.perf_counter() - t0) / repeat
