"""``python -m cuppe_runtime.cli``: the ``cuppe`` command where the script is not on PATH."""

import sys

from cuppe_runtime.cli import main

sys.exit(main())
