"""``python -m flexarm_mj.apps.cli``: the ``flexarm`` command."""

import sys

from flexarm_mj.apps.cli import main

sys.exit(main())
