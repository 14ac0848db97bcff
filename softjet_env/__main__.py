"""``python -m softjet_env ...`` is the ``softjet`` command."""

import sys

from .cli import main

sys.exit(main())
