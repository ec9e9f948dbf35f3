"""``python -m fixedtime``: the same command line as the ``fixedtime`` script."""

import sys

from .cli import main

sys.exit(main())
