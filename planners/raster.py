"""The pixel grid: distances to the walls, as the project's definitions measure them, and the
rings of traced contours.

A wall pixel is every pixel that is not free, and outside the image is wall. A pixel's distance to
the walls is from its centre to the nearest wall pixel's centre (exact Euclidean). The tests check
the morphology here (:func:`beyond`, :func:`within`) against the exact distance transform.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import cv2
import numpy as np
import numpy.typing as npt

__all__ = ["wall_distance_px", "disc_space", "disc_kernel", "beyond", "within", "traced_rings"]


def wall_distance_px(free: npt.NDArray[np.bool_]) -> npt.NDArray[np.float32]:
    """Per pixel, the distance from its centre to the nearest wall pixel's centre, in pixels
    (exact Euclidean; outside the image is wall, so a border pixel is 1 from it)."""
    padded = np.pad(free.astype(np.uint8), 1, constant_values=0)
    return np.asarray(cv2.distanceTransform(padded, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)[1:-1, 1:-1], dtype=np.float32)


def disc_space(distance_px: npt.NDArray[np.float32], radius_px: float) -> npt.NDArray[np.bool_]:
    """Pixels whose centre is more than ``radius_px`` from every wall pixel's centre.

    The distances are square roots of whole numbers of square pixels; for those within float32's
    rounding of the radius their rounded squares decide, so that rounding never decides a pixel
    that lies exactly at the radius."""
    out = distance_px > radius_px
    near = np.abs(distance_px - np.float32(radius_px)) <= 1e-3 * max(radius_px, 1.0)
    if near.any():
        d2 = np.rint(distance_px[near].astype(np.float64) ** 2)
        out[near] = d2 > radius_px * radius_px + 1e-9
    return out


def disc_kernel(radius_px: float) -> npt.NDArray[np.uint8]:
    """The pixel offsets at most ``radius_px`` from the centre (whole numbers of square pixels
    against the radius squared), as a structuring element."""
    k = int(math.floor(radius_px + 1e-9))
    dy, dx = np.mgrid[-k : k + 1, -k : k + 1]
    kernel: npt.NDArray[np.uint8] = ((dx * dx + dy * dy) <= radius_px * radius_px + 1e-9).astype(np.uint8)
    return kernel


def beyond(free: npt.NDArray[np.bool_], radius_px: float) -> npt.NDArray[np.bool_]:
    """Pixels whose centre is more than ``radius_px`` from every wall pixel's centre (outside the
    image is wall): an erosion by :func:`disc_kernel`, the same pixels as :func:`disc_space` of
    the walls' distance transform, twenty times faster."""
    k = int(math.floor(radius_px + 1e-9)) + 1
    padded = np.pad(free.astype(np.uint8), k, constant_values=0)
    return cv2.erode(padded, disc_kernel(radius_px), borderType=cv2.BORDER_CONSTANT, borderValue=0)[k:-k, k:-k].astype(
        bool
    )


def within(mask: npt.NDArray[np.bool_], radius_px: float) -> npt.NDArray[np.bool_]:
    """Pixels whose centre is at most ``radius_px`` from the centre of a pixel of ``mask``."""
    return cv2.dilate(
        mask.astype(np.uint8), disc_kernel(radius_px), borderType=cv2.BORDER_CONSTANT, borderValue=0
    ).astype(bool)


def traced_rings(
    hierarchy: npt.NDArray[np.int32], ring: Callable[[int, bool], npt.NDArray[np.float64] | None]
) -> list[tuple[npt.NDArray[np.float64], list[npt.NDArray[np.float64]]]]:
    """Shells and their holes from ``cv2.findContours(..., RETR_CCOMP, ...)``'s hierarchy:
    ``ring(i, is_shell)`` turns contour ``i`` into a ring (None: too small to keep)."""
    hier = hierarchy[0]
    out = []
    for i, hh in enumerate(hier):
        if hh[3] != -1:
            continue
        shell = ring(i, True)
        if shell is None:
            continue
        holes = []
        child = hh[2]
        while child != -1:
            r = ring(child, False)
            if r is not None:
                holes.append(r)
            child = hier[child][0]
        out.append((shell, holes))
    return out
