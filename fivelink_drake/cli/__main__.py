"""``python -m fivelink_drake.cli``: the same as the ``fivelink`` command."""
import sys

from . import main

sys.exit(main())
