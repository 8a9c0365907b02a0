"""The C part of the build: the road map's search (planners/_roadmap.c), a rectangle's coverage
(planners/_coverage.c) and the cuts of the cell decomposition (planners/_cells.c); see
planners/_native.py.

Everything else is in pyproject.toml. The extensions are optional: without a C compiler the
install still succeeds and the planners use their Python versions (the same plans, slower).
After editing a .c file, build again: pip install -e .
"""

import sys

from setuptools import Extension, setup

# No fused multiply-adds: the C search must round exactly as the Python one does.
flags = [] if sys.platform == "win32" else ["-O2", "-ffp-contract=off"]
setup(
    ext_modules=[
        Extension(f"planners.{name}", [f"planners/{name}.c"], extra_compile_args=flags, optional=True)
        for name in ("_roadmap", "_coverage", "_cells")
    ]
)
