"""Lives on an alternating terrain: long uphill and downhill stretches (issue 22's fifth terrain).

The terrain of `truth.montecarlo.SlopeSampler` with ``stretch`` L: a life's steps 0..L-1 take
slopes ~ N(+µ, σ), the next L ~ N(−µ, σ), and so on, each binned to the mesh's slope columns
(eq. 14). The chain of a policy is then periodic: step t uses the transient block Q₊ (slopes
~ N(+µ, σ)) when ⌊t / L⌋ is even and Q₋ otherwise, both on every mesh point
(`Question.T_mesh`, the same policy's column weights at the two means). From the nominal point
e₀, P(L > t) = e₀ Q_{φ(0)} ⋯ Q_{φ(t−1)} 1, so

    E[min(L, H)] = Σ_{t<H} P(L > t),      P(L ≤ H) = 1 − P(L > H),

what a simulation whose lives stop at H measures (`truth.how_many`). A policy that sees only
the state and its noisy slope estimate cannot see the phase: the optimal one for this terrain
is computed for the mixture ½ N(+µ, σ) + ½ N(−µ, σ) (`mixture_prior`), each step's choice as
good as the estimate allows, and the chain above then evaluates it on the true, alternating
sequence.
"""
from __future__ import annotations

import numpy as np

from ...errors import UserError
from ..chain.lives import capped_life
from ..chain.markov import slope_probabilities, transient


def mixture_prior(mesh, mu: float, sigma: float) -> np.ndarray:
    """P(s) over the mesh's slopes (sorted) of the terrain's two halves, ½ N(+µ, σ) + ½ N(−µ, σ)."""
    s = np.asarray(mesh.slopes, float)
    return 0.5 * (slope_probabilities(s, mu, sigma) + slope_probabilities(s, -mu, sigma))


def alternating_within(mesh, policy, mu: float, sigma: float, stretch: int, horizon: int) -> tuple[float, float]:
    """(E[min(L, H)], P(L ≤ H)) from the policy's nominal point on the alternating terrain
    (module docstring), H = `horizon`, the first stretch uphill (+µ)."""
    stretch, horizon = int(stretch), int(horizon)
    if stretch < 1 or horizon < 1:
        raise UserError(f"an alternating terrain needs a stretch and a horizon of >= 1 steps, got {stretch}, {horizon}")
    halves = [mesh.question(policy, m, sigma) for m in (mu, -mu)]
    start = halves[0].start
    steps = [transient(q.T_mesh).T.tocsr() for q in halves]  # p ↦ p Q as Qᵀ p
    for q in halves:
        q.release()
    return capped_life(steps, start, horizon, stretch)
