"""`fivelink design`: CMA-ES over a controller's references and gains, maximizing steps before failure.

* `space`: the normalized box u ∈ [0, 1]^d and its physical bounds (deg, s, gains).
* `objective`: a candidate's level-ground admissibility (graded) and its censored lives under
  common random numbers (`truth.montecarlo.simulate_many`); the geometric MLE and its interval.
* `search`: the ask/evaluate/tell loop of the `cma` package, a checkpoint per generation,
  ``resume``; the winner's re-measure on fresh seeds.
* `checkpoint`: the pickled state (CMA's, numpy's global generator, the history).
"""
