"""``python -m wbc.viz``: run the loopback meshcat server (see :func:`wbc.viz.bridge.main`)."""

import sys

from .bridge import main

sys.exit(main())
