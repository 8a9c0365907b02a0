"""The planners' C parts, when built, and whether to use them.

``_coverage.c`` is a rectangle's coverage, ``_cells.c`` the cuts of the cell decomposition.
setup.py builds them on install (optional: without a C compiler the install still works). The
Python versions (:func:`planners.coverage.rectangle_coverage`, :func:`planners.cells._cut_py`) are
their references: both give the same plans, bit for bit. Set ``CUPPE_PURE_PYTHON=1`` to use Python only
(slower; docs/performance.md has the figures). ``cuppe --version`` says
which is in use; where the C parts were not built, the first ``cuppe`` command warns once
(:mod:`cuppe_runtime.cli._c_parts`).
"""

from __future__ import annotations

import os

__all__ = ["BUILT", "ENABLED", "cuts", "rectangle"]

BUILT = True
"""Whether the C parts are importable."""
try:
    from planners._cells import cuts
    from planners._coverage import rectangle
except ImportError:  # pragma: no cover - no C compiler where it was installed
    # Typed as the C parts (their .pyi), not as optional: only called where BUILT or ENABLED holds.
    rectangle = cuts = None  # type: ignore[assignment]
    BUILT = False
ENABLED = BUILT and not os.environ.get("CUPPE_PURE_PYTHON")
"""Whether the planners use them (each rectangle's coverage, the cuts)."""
