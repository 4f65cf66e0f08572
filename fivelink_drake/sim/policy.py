"""The walk policies, now `fivelink_drake.policy` (below both engines); re-exported here."""
from ..policy import CHOOSER_STREAM, Chooser, checked_choice, chooser_rng, make_policy  # noqa: F401
