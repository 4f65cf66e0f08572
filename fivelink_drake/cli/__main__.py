"""``python -m fivelink_drake.cli``: the same as the ``fivelink`` command."""
import sys

from . import main

if __name__ == "__main__":  # importing this module (the API reference does) runs nothing
    sys.exit(main())
