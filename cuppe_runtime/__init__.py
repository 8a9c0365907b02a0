"""Everything of Cupp-E that touches the outside world: files, pictures, the command line
(and, as the project grows, zenoh and MCAP)."""

from __future__ import annotations

__version__ = "0.1.0"
"""The version in ``pyproject.toml``, written here too (a test keeps them equal): asking
``importlib.metadata`` would cost every command and every worker 40 ms of start-up."""

__all__ = ["__version__"]
