"""``python -m svfb.cli``: the same as the ``svfb`` command."""

import sys

from svfb.cli import main

sys.exit(main())
