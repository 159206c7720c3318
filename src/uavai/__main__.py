"""``python -m uavai``: the command line."""

import sys

from uavai.cli import main

sys.exit(main())
