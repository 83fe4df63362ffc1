"""``python -m analysis``: the ``halfcar`` command line."""

import sys

from .cli import main

sys.exit(main())
