import sys

from uavai.cli import main

sys.exit(main())
