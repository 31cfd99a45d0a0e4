"""``python -m dynstack ...``: the command line (see :mod:`dynstack.cli`)."""

import sys

from dynstack.cli import main

sys.exit(main())
