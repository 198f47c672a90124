"""``python -m tf_core.baseline``: the SUMO baseline sweep (see :mod:`.sweep`)."""

import sys

from .sweep import main

sys.exit(main())
