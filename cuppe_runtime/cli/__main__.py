"""``python -m cuppe_runtime.cli``: the ``cuppe`` command where the script is not on PATH."""

from cuppe_runtime.cli import script

script()
