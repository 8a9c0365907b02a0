"""The C part of the build: the road map's search (planners/_roadmap.c).

Everything else is in pyproject.toml. The extension is optional: without a C compiler the install
still succeeds and planners.roadmap falls back to its Python search (the same routes, slower).
"""

import sys

from setuptools import Extension, setup

# No fused multiply-adds: the C search must round exactly as the Python one does.
flags = [] if sys.platform == "win32" else ["-O2", "-ffp-contract=off"]
setup(ext_modules=[Extension("planners._roadmap", ["planners/_roadmap.c"], extra_compile_args=flags, optional=True)])
