"""Analysis: meshing the step-to-step map (Section IV-B), Markov chains, safety, policies."""
