"""Floor colour learning and floor boundary points (paper Section 3.1.1, eqs. 6-9).

1. :func:`ward_floor_colours` learns representative floor colours from pixels of a patch of
   floor known to be free, by the paper's Ward-style agglomeration (eq. 6, with the *norm* of
   each datum's deviation, not its square as in textbook Ward) and its stopping rule (eqs. 7, 8).
2. :func:`floor_distance` is eq. 9's Mahalanobis distance to the nearest representative colour.
3. :class:`RayGrid` samples the usable annulus along 360 rays (one per degree) with one
   precomputed ``cv2.remap``; :func:`scan_boundary` finds, per ray, the first of ``p``
   consecutive non-floor samples (eq. 9 failing at that ray's threshold sigma); :func:`window_rays` is how
   many rays a tracking window reaches on that grid.
4. :func:`lit_floor_distance` is eq. 9's distance to the floor colours as they look in shadow and
   under specular highlights (:class:`FloorLight`; an option of the probabilistic detector).
"""

from probdet.floor.boundary import Boundary, RayGrid, first_runs, scan_boundary, window_rays
from probdet.floor.colours import FloorColours, FloorDistanceTable, floor_distance, ward_floor_colours
from probdet.floor.floor_params import FloorParams
from probdet.floor.floor_scale import floor_translation_error, span_translation_error
from probdet.floor.free_space import FreeSpace, free_space_pixels
from probdet.floor.lighting import (
    FloorLight,
    clipped_runs_off_floor,
    clipped_samples,
    clipped_within_floor,
    lit_floor_distance,
)
from probdet.floor.parallax import FloorMotion, floor_motion_nonfloor

__all__ = [
    "FloorColours",
    "ward_floor_colours",
    "floor_distance",
    "FloorDistanceTable",
    "RayGrid",
    "Boundary",
    "first_runs",
    "scan_boundary",
    "window_rays",
    "FloorParams",
    "FreeSpace",
    "free_space_pixels",
    "FloorLight",
    "lit_floor_distance",
    "clipped_samples",
    "clipped_within_floor",
    "clipped_runs_off_floor",
    "FloorMotion",
    "floor_motion_nonfloor",
    "floor_translation_error",
    "span_translation_error",
]
