"""The mesh's Markov chain as arrays (Section IV-C): transition matrices from the map M and
per-point column weights, eigenvalues and exact solves (`markov`), lives walked on the chain and
their estimators (`lives`), and the nearest mesh point of a state (`nearest`). Nothing here
reads a file or simulates; everything above builds on it."""
