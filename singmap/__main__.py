"""``python -m singmap``: the ``singmap`` command line."""

import sys

from singmap.cli import main

sys.exit(main())
