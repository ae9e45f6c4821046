"""``python -m uavrig.cli``: the ``uavrig`` command."""

import sys

from uavrig.cli.app import main

sys.exit(main())
