"""``python -m gough_design``: the command-line interface."""

import sys

from .cli import main

sys.exit(main())
