"""The C part of the build: a rectangle's coverage (planners/_coverage.c) and the cuts of the cell
decomposition (planners/_cells.c); see planners/_native.py.

Everything else is in pyproject.toml. The extensions are optional: without a C compiler the
install still succeeds and the planners use their Python versions (the same plans, slower).
After editing a .c file, build again: pip install -e .

``CUPPE_STRICT_C=1`` (as CI sets it) builds them with ``-Wall -Wextra -Werror`` and makes them
required: a warning, or no compiler, fails the install. ``0`` or unset: the lenient build.
"""

import os
import sys

from setuptools import Extension, setup

STRICT_ENV = "CUPPE_STRICT_C"


def strict_build(environ: "os._Environ[str] | dict[str, str]") -> bool:
    """Whether ``environ`` asks for the strict build; a value other than 1, 0 or empty stops the
    build, naming it (a typo must not quietly give the lenient build)."""
    value = environ.get(STRICT_ENV, "")
    if value not in ("", "0", "1"):
        raise SystemExit(f"setup.py: error: {STRICT_ENV}={value!r}: expected 1 (strict C build) or 0 (lenient)")
    return value == "1"


strict = strict_build(os.environ)
# No fused multiply-adds: the C parts must round exactly as their Python versions do.
flags = [] if sys.platform == "win32" else ["-O2", "-ffp-contract=off"]
if strict and sys.platform != "win32":
    flags += ["-Wall", "-Wextra", "-Werror"]
setup(
    ext_modules=[
        Extension(f"planners.{name}", [f"planners/{name}.c"], extra_compile_args=flags, optional=not strict)
        for name in ("_coverage", "_cells")
    ]
)
