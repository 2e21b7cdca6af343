"""``python -m packexplore``: the same command line as the ``packexplore`` script."""

import sys

from packexplore.cli import main

sys.exit(main())
