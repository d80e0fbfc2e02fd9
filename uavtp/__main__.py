import sys

from uavtp.cli import main

sys.exit(main())
