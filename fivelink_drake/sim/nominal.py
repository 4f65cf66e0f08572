"""The nominal states, now `fivelink_drake.nominal` (below both engines); re-exported here."""
from ..nominal import GUESS_QD1, Settling, nominal_state, reference_guess, settle  # noqa: F401
