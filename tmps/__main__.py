"""``python -m tmps ...``: the same command line as ``tmps ...`` (``tmps.cli``)."""

import sys

from .cli import main

if __name__ == "__main__":  # importing the module (tests/test_imports.py) runs nothing
    sys.exit(main())
