"""Everything of Cupp-E that touches the outside world: files, pictures, the command line
(and, as the project grows, zenoh and MCAP)."""

from __future__ import annotations

from importlib import metadata

try:
    __version__ = metadata.version("cuppe")
except metadata.PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0+unknown"

__all__ = ["__version__"]
