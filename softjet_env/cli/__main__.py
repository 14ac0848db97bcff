"""``python -m softjet_env.cli ...`` is the ``softjet`` command too (as ``python -m softjet_env``)."""

import sys

from . import main

sys.exit(main())
