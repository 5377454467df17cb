"""``python -m twolink_pin.cli``."""

import sys

from . import main

sys.exit(main())
