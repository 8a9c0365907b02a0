"""Maps bundled with Cupp-E (installed as the package ``cuppe_maps``).

``institute.pgm`` is the default map: an institute floor of 150 x 80 m at 10 px per metre, made by
``cuppe make-map --width-px 1500 --height-px 800 --cups 150 --seed 2012`` (see
:mod:`planners.buildings`); ``institute.yaml`` is its map_server sidecar.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

__all__ = ["bundled", "names", "DEFAULT"]

DEFAULT = "institute"


def names() -> list[str]:
    """Names of the bundled maps (their YAML sidecars without the suffix)."""
    return sorted(p.name[:-5] for p in resources.files(__name__).iterdir() if p.name.endswith(".yaml"))


def bundled(name: str = DEFAULT) -> Path:
    """Path of a bundled map's YAML sidecar."""
    return Path(str(resources.files(__name__) / f"{name}.yaml"))
