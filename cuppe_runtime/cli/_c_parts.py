"""Whether the planners' C parts are active: a note for ``cuppe --version``, and a warning, once,
where they were not built.

setup.py builds the C parts as optional extensions, so an install without a C compiler succeeds,
and pip hides what the build printed about it: the planners then run in Python only, the same
plans about 1.5 x slower. The first ``cuppe`` command after such an install says so on stderr.

"Once" is once per install and user: the warning leaves a marker file in the user's cache folder
(``$XDG_CACHE_HOME/cuppe/``, else ``~/.cache/cuppe/``) named after the folder the planners are
installed in. Once per process would repeat it on every command of a script and on each of the
five processes of ``cuppe mission``, until nobody reads it; a new install elsewhere (another venv)
warns again, and ``cuppe --version`` tells at any time. Where no marker can be written (a
read-only home), every command warns, except the workers that ``cuppe mission`` starts: their
launcher has said it. ``CUPPE_PURE_PYTHON=1`` turns built C parts off on purpose: no warning.
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path
from typing import TextIO

from cuppe_runtime import __version__

__all__ = ["describe", "marker_path", "warn_once", "WARNING"]

WARNING = (
    "cuppe: warning: the planners' C parts were not built (no C compiler when cuppe was installed): "
    "planning runs in Python, about 1.5 x slower; install gcc or clang and reinstall cuppe to build them "
    "(said once; 'cuppe --version' tells)"
)


def describe() -> str:
    """How the planners run, for ``cuppe --version``: ``C parts active``, or why not."""
    from planners import _native

    if _native.ENABLED:
        return "C parts active"
    if _native.BUILT:
        return "C parts built, off: CUPPE_PURE_PYTHON is set"
    return "C parts not built: pure Python, planning about 1.5 x slower"


def marker_path() -> Path:
    """The file whose presence means this install has warned already."""
    import planners

    cache = os.environ.get("XDG_CACHE_HOME", "")
    folder = Path(cache) if os.path.isabs(cache) else Path.home() / ".cache"
    install = str(Path(planners.__file__).resolve().parent)
    digest = hashlib.sha256(f"{install}\n{__version__}".encode()).hexdigest()[:16]
    return folder / "cuppe" / f"no-c-parts-warned-{digest}"


def warn_once(stream: TextIO | None = None) -> bool:
    """Warn on ``stream`` (stderr) when the C parts are not built and this install has not warned
    yet; True when it warned."""
    from planners import _native

    if _native.BUILT:
        return False
    from cuppe_runtime.workers import PARENT_ENV

    if os.environ.get(PARENT_ENV):  # a worker of `cuppe mission`, which has warned
        return False
    marker = marker_path()
    if marker.exists():
        return False
    print(WARNING, file=stream or sys.stderr, flush=True)
    try:
        marker.parent.mkdir(parents=True, exist_ok=True)
        marker.write_text(f"{Path(_native.__file__).resolve().parent}\n", encoding="utf-8")
    except OSError:  # no cache folder to write to: warn again next time rather than never
        pass
    return True
