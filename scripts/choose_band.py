"""Choose SimpleSwitching's band by measurement on the chain (policies.BAND).

For each band (lo, hi) (deg) the score is the mean over Fig. 9's questions (µ = -10…10 step 4,
σ = 1, 1.5, 2, 3 deg) of log10 of eq. 15's expected steps (capped at 1e8, where the chain's
answers stop being meaningful), from controller 1's nominal point, with σn = policies.SIGMA_N.
Prints the table and the best band; the empty band (always controller 2) and the full band
(always controller 1) are candidates too.

    .venv/bin/python scripts/choose_band.py out/mesh.npz
"""
import sys

import numpy as np

from fivelink_drake.analysis.questions.mesh import Mesh
from fivelink_drake.analysis.questions.policies import SimpleSwitching

CAP = 1e8


def score(mesh, band):
    policy = SimpleSwitching(band=band)
    vals = [mesh.question(policy, float(mu), sg).steps_eq15
            for sg in (1.0, 1.5, 2.0, 3.0) for mu in range(-10, 11, 4)]
    return float(np.mean(np.log10(np.minimum(vals, CAP))))


def main(path):
    mesh = Mesh.load(path)
    bands = [(lo, hi) for lo in (-4, -2, -1, 0) for hi in (0, 1, 2, 4) if lo <= hi]
    bands += [(20.0, 20.0), (-30.0, 30.0)]  # never controller 1 (-> always 2), always controller 1
    rows = sorted(((score(mesh, b), b) for b in bands), reverse=True)
    for s, b in rows:
        print(f"band {b[0]:g}..{b[1]:g} deg: mean log10 steps {s:.3f}")
    print(f"best: {rows[0][1]}")


if __name__ == "__main__":
    main(sys.argv[1])
