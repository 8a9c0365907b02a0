"""Types of the C cuts (``_cells.c``); :func:`planners.cells._cut_py` is their reference."""

import numpy as np
import numpy.typing as npt

def cuts(
    v: npt.NDArray[np.float64],
    u: npt.NDArray[np.float64],
    w: npt.NDArray[np.float64],
    cd: npt.NDArray[np.float64],
    seg_p: npt.NDArray[np.float64],
    seg_q: npt.NDArray[np.float64],
    reach: float,
    sweep_above: float = 2e7,
    /,
) -> bytes:
    """The cuts, each as four float64 (from x, y, to x, y), in the order made."""
