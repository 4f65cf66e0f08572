"""The executors, now `fivelink_drake.analysis.executors` (shared by every analysis subpackage);
re-exported here for the command line."""
from ..executors import (DaskExecutor, ProcessExecutor, SerialExecutor, make_executor, settled_nominal,  # noqa: F401
                         step_map, step_rows)
