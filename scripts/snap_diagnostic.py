"""Where a mesh's chain departs from the real map along real lives (a diagnostic, not a test).

Walks `LIVES` lives of the compiled step map from the question's nominal state on the mesh's
slope columns (eq. 14's probabilities), at most `MAX_STEPS` steps each. At every step the real
pre-impact state is snapped to its nearest mesh point (the mesh's metric), and the real step is
compared with the chain's transition of that (point, column):

* per-step failure: real, and the chain's at the snapped pairs (a failure boundary the mesh
  misplaces shows up as a difference here, and in the confusion counts);
* successor agreement: how often the chain's next point is the point the real successor snaps
  to (drift the chain does not follow shows up here);
* the snapping distance d (metric units; a cell's radius is 1).

    .venv/bin/python scripts/snap_diagnostic.py out/mesh.npz 1 3 1 [LIVES]

Measured (README, "The round before"), controller 1 on N(3°, 1°): on a 32,225-point mesh with
the metric clipped at 30 (2,000 lives) real failure 0.0008 per step, chain 0.0005 at the snapped
pairs, successor agreement 0.896; on the 113,000-point default of that round (300 lives, 29 s)
0.0008, 0.0007, 0.878; on the scoped controller-1 mesh (configs/c1.toml, 100 lives, 8 s) 0.0007,
0.0008, 0.899.
"""
import sys
import time

import numpy as np

from fivelink_drake.analysis.chain import markov
from fivelink_drake.analysis.questions.mesh import Mesh
from fivelink_drake.analysis.executors import step_rows
from fivelink_drake.analysis.chain.nearest import NearestPoint

MAX_STEPS = 400
SEED = 5


def walk(mesh, controller, mu, sigma, lives):
    """Per step of every life: (snapping distance, real failed, chain failed, same successor)."""
    P, M, cols = mesh["P"], mesh["M"], mesh["columns"]
    n = len(P)
    near = NearestPoint(mesh)
    rng = np.random.default_rng(SEED)
    w = markov.point_weights(mesh, controller, mu, sigma)[0]
    X = np.repeat(P[mesh.nominal_point(controller)][None], lives, 0)
    alive = np.ones(lives, bool)
    rows = []
    for _ in range(MAX_STEPS):
        act = np.flatnonzero(alive)
        if not len(act):
            break
        k = rng.choice(len(cols), size=len(act), p=w)
        i, d = near(X[act])
        res = step_rows(X[act], cols[k, 0].astype(np.int64), cols[k, 1], mesh.check_liftoff)
        real_fail = res["codes"] != 0
        chain_next = M[i, k]
        same = np.zeros(len(act), bool)
        if (~real_fail).any():
            same[~real_fail] = near(res["x_next"][~real_fail])[0] == chain_next[~real_fail]
        rows.append(np.column_stack([d, real_fail, chain_next == n, same]))
        X[act[~real_fail]] = res["x_next"][~real_fail]
        alive[act[real_fail]] = False
    return np.concatenate(rows), int(alive.sum())


def main(path, controller, mu, sigma, lives=2000):
    mesh = Mesh.load(path)
    controller = controller if controller == "random" else int(controller)
    t0 = time.perf_counter()
    R, censored = walk(mesh, controller, float(mu), float(sigma), int(lives))
    d, real, chain, same = R[:, 0], R[:, 1] > 0, R[:, 2] > 0, R[:, 3] > 0
    both_ok = ~real & ~chain
    print(f"{controller} N({mu}, {sigma}): {lives} lives, {len(R)} steps ({censored} still alive at {MAX_STEPS}), "
          f"{time.perf_counter() - t0:.0f} s")
    print(f"failure per step: real {real.mean():.4f}, chain at the snapped (point, column) {chain.mean():.4f}; "
          f"both {np.mean(real & chain):.4f}, real only {np.mean(real & ~chain):.4f}, chain only {np.mean(~real & chain):.4f}")
    print(f"chain successor = the real successor's nearest point: {same[both_ok].mean():.3f} of the steps both survive")
    print(f"snapping distance d: mean {d.mean():.3f}, share outside the cell (d > 1) {np.mean(d > 1):.4f}")


if __name__ == "__main__":
    if len(sys.argv) not in (5, 6):
        sys.exit(__doc__)
    main(*sys.argv[1:])
