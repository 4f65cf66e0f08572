"""The walk records, now `fivelink_drake.records` (below both engines); re-exported here."""
from ..records import DEG, StepDiagnostics, StepRecord, WalkLog, check_state  # noqa: F401
