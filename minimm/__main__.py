"""``python -m minimm`` is the ``minimm`` command."""

import sys

from minimm.cli import main

sys.exit(main())
