"""The front end shared by the boundary-point detectors: floor learning, ray scan, history.

It composes the stages (camera, floor, tracking) and keeps a short ring buffer of past frames
so that a detector can compare frame ``t`` with frame ``t - dt`` on every frame.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import cv2
import numpy as np
from scipy.stats import chi2

from probdet._jit import twin
from probdet.camera import HyperbolicMirror
from probdet.detectors import _frontend_compiled
from probdet.detectors.base import Frame
from probdet.detectors.gain import gain_sample, median_gain
from probdet.errors import InputError
from probdet.floor import (
    Boundary,
    FloorColours,
    FloorDistanceTable,
    FloorLight,
    FloorMotion,
    FloorParams,
    FreeSpace,
    RayGrid,
    clipped_runs_off_floor,
    first_runs,
    floor_motion_nonfloor,
    free_space_pixels,
    lit_floor_distance,
    scan_boundary,
    span_translation_error,
    ward_floor_colours,
    window_rays,
)
from probdet.odometry import relative_motion
from probdet.tracking import to_gray

__all__ = ["FrameRecord", "FrontEnd", "circular_range_min"]


@dataclass(slots=True)
class FrameRecord:
    """What the front end keeps of one frame.

    ``boundary_uv`` (R, 2) holds each ray's boundary pixel (NaN where none), ``found`` (R,)
    whether there is one, and ``points_m`` (R, 2) its floor point in the robot frame [m] (NaN
    where none); ``distance`` (R, S) is eq. 9's distance along every ray sample as uint8 codes
    (:meth:`probdet.floor.FloorDistanceTable.code_lookup_packed`), what :meth:`FrontEnd.scan` takes.
    """

    index: int
    t: float
    pose: np.ndarray
    gray: np.ndarray
    distance: np.ndarray
    boundary_uv: np.ndarray
    found: np.ndarray
    points_m: np.ndarray
    step_gain: float = np.nan  # global gain from the previous record's grey image to this one's [1] (NaN: unknown
    # or not measured; measured when a stage uses it: FrontEnd(measure_gain=True), follow_gain, motion_test)


def circular_range_min(values: np.ndarray, start: np.ndarray, length: np.ndarray) -> np.ndarray:
    """``min(values[start .. start + length - 1])`` (K,) over a circular array, for every query.

    A sparse table of minima over power-of-two runs answers each query with two lookups
    (vectorised over queries). ``values`` (n,); ``start`` (K,) any integers (taken modulo n);
    ``length`` (K,) in 1..n.
    """
    v = np.asarray(values, dtype=float)
    n = v.size
    length = np.asarray(length, dtype=np.intp)
    levels = [v]
    while (1 << len(levels)) <= length.max():
        prev, s = levels[-1], 1 << (len(levels) - 1)
        levels.append(np.minimum(prev, np.concatenate([prev[s:], prev[:s]])))  # runs of 2s
    table = np.stack(levels)
    j = np.floor(np.log2(length)).astype(np.intp)
    a = np.mod(start, n)
    b = np.mod(a + length - (1 << j), n)
    return np.minimum(table[j, a], table[j, b])


_GAIN_UNIT = 3e-3  # a global gain this close to 1 leaves the frame as it is (as the tracker's, gain.py)


class FrontEnd:
    """Floor colours from the first frame's free space, the ray grid and a history of frames.

    Parameters
    ----------
    camera : HyperbolicMirror
    params : FloorParams
    free_space : FreeSpace
        Object with ``x`` and ``y`` (lo, hi) ranges [m] in the robot frame of the first frame.
    history : int
        Number of past frames kept; the detectors' lag ``dt`` must fit in it.
    window_px : int
        The tracking window [px]; the default rim margin is half of it.
    max_sigma : float
        The largest eq. 9 threshold the detector will scan with [1]; distances are coded
        finely up to twice it.
    light : FloorLight, optional
        With ``light.lit_floor``, the scan measures the distance to the floor under shade and
        highlights (:func:`probdet.floor.lit_floor_distance`) instead of eq. 9's.
    measure_gain : bool
        Measure each frame's global gain to the previous one into its record (``step_gain``), for a
        detector that matches its tracking images by it; the floor options that use the gain measure it
        anyway. One measurement a frame serves them all.
    """

    def __init__(
        self,
        camera: HyperbolicMirror,
        params: FloorParams,
        free_space: FreeSpace,
        history: int,
        window_px: int = 15,
        max_sigma: float = 8.0,
        light: FloorLight | None = None,
        measure_gain: bool = False,
    ):
        if not (np.isfinite(max_sigma) and max_sigma > 0):
            raise InputError(f"max_sigma={max_sigma} must be a positive number")
        self.max_sigma = float(max_sigma)
        self.measure_gain = measure_gain or params.follow_gain or params.motion_test > 0
        self.light = light if light is not None and light.lit_floor else None
        self.camera = camera
        self.params = params
        self.rim_margin_px = params.rim_margin_px if params.rim_margin_px >= 0 else (window_px + 1) / 2
        lo, hi = camera.r_min_px + params.edge_margin_px, camera.floor_r_max_px - self.rim_margin_px
        self._scan_band_px = (lo, hi)  # the image radii a boundary may lie at (_within_margins)
        if not lo < hi:  # every boundary would be dropped: no detection at all, silently
            rim = (
                f"rim_margin_px={params.rim_margin_px:g}"
                if params.rim_margin_px >= 0
                else f"the rim margin {self.rim_margin_px:g} px (half the {window_px} px tracking window; "
                "floor.rim_margin_px sets it)"
            )
            raise InputError(
                f"floor: edge_margin_px={params.edge_margin_px:g} and {rim} leave nothing of the camera's floor "
                f"annulus {camera.r_min_px:g}-{camera.floor_r_max_px:g} px to scan"
            )
        self.free_space = free_space
        self.grid = RayGrid.build(camera, n_rays=params.n_rays)
        self.colours: FloorColours | None = None
        self.gain = 1.0  # global gain of the current frame since the floor was learnt (params.follow_gain)
        self._gain_sample: np.ndarray | None = None
        self.table: FloorDistanceTable | None = None
        self._clamp_maps: tuple[np.ndarray, np.ndarray] | None = None
        self._floor_motion: FloorMotion | None = None  # params.motion_test: the grid's floor points
        self._prev_bgr: np.ndarray | None = None  # ... and the last frame's colours
        self._motion_gate = float(chi2.ppf(params.motion_test, 1)) if params.motion_test > 0 else np.inf
        self.records: deque[FrameRecord] = deque(maxlen=max(2, history))

    def learn(self, image: np.ndarray) -> FloorColours:
        """Learn the representative floor colours from the free-space pixels of ``image``."""
        mask = free_space_pixels(self.camera, self.free_space.x, self.free_space.y, image.shape[:2])
        data = image[mask].reshape(-1, image.shape[2] if image.ndim == 3 else 1).astype(float)
        if data.shape[1] != 3:
            raise InputError("floor learning needs 3-channel colour images")
        if data.shape[0] < 2 * self.params.T_N:
            raise InputError(
                f"the free_space rectangle covers only {data.shape[0]} pixels of the "
                "usable annulus: too few to learn the floor colour"
            )
        if data.shape[0] > self.params.max_colour_data:
            idx = np.linspace(0, data.shape[0] - 1, self.params.max_colour_data).astype(int)
            data = data[idx]
        self.colours = ward_floor_colours(
            data,
            T_D=self.params.T_D,
            T_N=self.params.T_N,
            robust_h=self.params.robust_h,
            support=self.params.texture_support,
            sigma_ref=self.max_sigma,
        )
        if self.light is None:
            self.table = FloorDistanceTable.build(self.colours, d_max=2.0 * self.max_sigma, lazy=True)
        else:
            light = self.light
            self.table = FloorDistanceTable.build(
                self.colours,
                d_max=2.0 * self.max_sigma,
                lazy=True,
                distance=lambda c, fc: lit_floor_distance(c, fc, light, sigma_start=self.max_sigma),
            )
        return self.colours

    def distance(self, image: np.ndarray) -> np.ndarray:
        """Eq. 9 distance (R, S) along every ray sample of ``image``, float32."""
        if self.table is None:
            self.learn(image)
        return self.table.lookup(self.grid.sample(image))

    def distance_codes(self, image: np.ndarray, sigma: np.ndarray | None = None) -> np.ndarray:
        """Eq. 9 distance (R, S) along every ray sample of ``image`` as uint8 codes (for :meth:`scan`).

        With the floor tested under highlights and the scan's per-ray thresholds ``sigma`` (R,) given, a run of
        samples the sensor clipped in every channel stays floor only where floor follows it on its ray
        (:func:`probdet.floor.clipped_within_floor`).
        """
        if self.table is None:
            self.learn(image)
        packed = self.grid.sample_packed(image)
        codes = self.table.code_lookup_packed(packed)
        light = self.light
        if (
            sigma is not None
            and light is not None
            and light.highlight
            and int(image.max()) >= light.saturation_level  # one pass over the bytes: most frames clip nothing
        ):
            codes = clipped_runs_off_floor(codes, packed, self.table.threshold_codes(sigma), light.saturation_level)
        return codes

    def tracking_image(self, image: np.ndarray) -> np.ndarray:
        """Grey image for Lucas-Kanade with everything outside the usable annulus filled in.

        The robot's own body (inside ``r_min_px``) and the mirror rim (outside ``r_max_px``) are
        fixed in the image and would pull tracking windows that overlap them; each pixel there
        takes the value of the nearest annulus pixel on its ray (a precomputed radial clamp), so
        the fill has no radial gradient and cannot anchor a track.
        """
        gray = to_gray(image)
        if gray is image:  # a grey input is filled in place below: work on a copy
            gray = gray.copy()
        if self._clamp_maps is None:
            h, w = gray.shape
            v, u = np.mgrid[0:h, 0:w].astype(np.float64)
            du, dv = u - self.camera.cx, v - self.camera.cy
            r = np.hypot(du, dv)
            outside = (r < self.camera.r_min_px + 1.0) | (r > self.camera.r_max_px - 1.0)
            rc = np.clip(r, self.camera.r_min_px + 1.0, self.camera.r_max_px - 1.0)
            k = np.where(r > 0, rc / np.maximum(r, 1e-9), 0.0)
            su = np.clip(np.rint(self.camera.cx + du * k), 0, w - 1).astype(np.intp)
            sv = np.clip(np.rint(self.camera.cy + dv * k), 0, h - 1).astype(np.intp)
            self._clamp_maps = (np.flatnonzero(outside), (sv * w + su).ravel()[outside.ravel()])
        dst, src = self._clamp_maps
        flat = gray.reshape(-1)  # a view of the fresh grey image: filled in place (the gather
        flat[dst] = flat[src]  # on the right is complete before the scatter writes)
        return gray

    def observe(self, frame: Frame, sigma: np.ndarray) -> FrameRecord:
        """Scan ``frame`` with per-ray thresholds ``sigma`` (R,), store and return its record."""
        if frame.image.ndim != 3 or frame.image.shape[2] != 3:
            raise InputError(f"frame {frame.index}: expected an (H, W, 3) colour image, got shape {frame.image.shape}")
        if self.records and frame.t <= self.records[-1].t:
            raise InputError(
                f"frame {frame.index}: time {frame.t} s does not increase (previous {self.records[-1].t} s)"
            )
        if not np.all(np.isfinite(frame.pose)):
            raise InputError(f"frame {frame.index}: odometry pose is not finite: {frame.pose}")
        if frame.image.dtype != np.uint8:
            raise InputError(f"frame {frame.index}: expected 8-bit colour, got {frame.image.dtype}")
        gray = self.tracking_image(frame.image)
        step_gain = self._step_gain(gray)
        dist = self.distance_codes(self._at_learnt_light(frame.image, step_gain), sigma)
        if self.params.motion_test > 0 and self.records:
            pose = np.asarray(frame.pose, dtype=float)
            dist, uv, found = self._with_floor_motion(dist, sigma, gray, frame.image, pose, step_gain)
        else:
            uv, found = self.scan(dist, sigma)
        if self.params.motion_test > 0:
            self._prev_bgr = frame.image
        rec = FrameRecord(
            index=frame.index,
            t=frame.t,
            pose=np.asarray(frame.pose, dtype=float),
            gray=gray,
            distance=dist,
            boundary_uv=uv,
            found=found,
            points_m=self.camera.floor_point(uv).points_robot_m,
            step_gain=step_gain,
        )
        self.records.append(rec)
        return rec

    def _step_gain(self, gray: np.ndarray) -> float:
        """The global gain from the last record's grey image to ``gray`` [1], for the stages that use it
        (``measure_gain``): the median brightness ratio over a fixed sample of annulus pixels
        (:func:`probdet.detectors.gain.median_gain`, robust to what moves); NaN when unknown, not
        needed, or there is no previous frame."""
        if not self.records or not self.measure_gain:
            return np.nan
        if self._gain_sample is None:
            self._gain_sample = gain_sample(self.camera, gray.shape)
        return median_gain(self.records[-1].gray, gray, self._gain_sample)

    def _with_floor_motion(
        self, dist: np.ndarray, sigma: np.ndarray, gray: np.ndarray, bgr: np.ndarray, pose: np.ndarray, gain: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``dist`` (R, S) codes with the samples that fail the floor-motion test (``params.motion_test``,
        :func:`probdet.floor.floor_motion_nonfloor`) set to the largest code (not floor at any
        threshold), and the boundary pixels (R, 2) and found flags (R,) of :meth:`scan` on them.
        ``gain`` is the step's global gain (NaN: unknown, taken as 1)."""
        prev = self.records[-1]
        if self._floor_motion is None:
            self._floor_motion = FloorMotion.build(self.camera, self.grid)
        thresholds = self.table.threshold_codes(sigma)
        b = scan_boundary(dist, thresholds, self.grid, p=self.params.p)
        first = np.where(b.found, np.searchsorted(self.grid.radius_px, b.radius_px), dist.shape[1])
        moved = floor_motion_nonfloor(
            self._floor_motion,
            self.camera,
            self.grid,
            self._prev_bgr,
            bgr,
            prev.gray,
            gray,
            relative_motion(prev.pose, pose),
            first,
            threshold=self._motion_gate,
            align_px=self.params.motion_align_px,
            align_frac=self.params.motion_align_frac,
            gain=gain if np.isfinite(gain) and gain > 0 else 1.0,
            light_ratio_max=self.params.motion_light_max,
            ray_step=self.params.motion_ray_step,
            sample_step=self.params.motion_sample_step,
        )
        dist, changed, first, found = _rescan_moved(dist, moved, thresholds, self.params.p)  # only these moved
        if changed.size:
            radius = np.where(found, self.grid.radius_px[np.minimum(first, dist.shape[1] - 1)], np.nan)
            b.radius_px[changed], b.found[changed] = radius, found
            b.pixels_uv[changed] = self.grid.pixel(changed, radius)
        return dist, *self._within_margins(b)

    def floor_step_error(self, baseline_m: float) -> tuple[float, float] | None:
        """The odometry's translation error up to the last frame, read from the floor's own texture over the
        kept frames (:func:`probdet.floor.span_translation_error`, ``baseline_m`` [m]): ``(delta, var)``, the true
        translation ``1 + delta`` times the odometry's; None without the floor-motion test or a long enough span."""
        if self._floor_motion is None or not self.records:
            return None
        cur = self.records[-1]
        return span_translation_error(
            self._floor_motion, self.camera, self.grid, [(r.pose, r.gray, r.step_gain) for r in self.records],
            cur.boundary_uv, cur.found, baseline_m=baseline_m, threshold=self._motion_gate,
            align_px=self.params.motion_align_px, align_frac=self.params.motion_align_frac,
        )  # fmt: skip

    def _at_learnt_light(self, image: np.ndarray, step_gain: float) -> np.ndarray:
        """``image`` divided by the global gain since the floor was learnt (``params.follow_gain``), else itself.

        The gain is chained over consecutive frames, each ``step_gain`` (:meth:`_step_gain`); a frame
        whose gain is unknown (NaN) keeps the chain.
        """
        if not self.params.follow_gain:
            return image
        if np.isfinite(step_gain) and step_gain > 0:
            self.gain *= step_gain
        if abs(self.gain - 1.0) < _GAIN_UNIT:
            return image
        return cv2.convertScaleAbs(image, alpha=1.0 / self.gain)

    def scan(
        self, distance: np.ndarray, sigma: np.ndarray, rays: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Boundary pixels (K, 2) and found flags (K,) of ``rays`` (all when None), edges excluded.

        ``distance`` (R, S) holds the uint8 codes of :meth:`distance_codes` (a frame record's
        ``distance``) and ``sigma`` (R,) the per-ray thresholds [1].
        """
        return self._within_margins(
            scan_boundary(distance, self.table.threshold_codes(sigma), self.grid, p=self.params.p, rays=rays)
        )

    def _within_margins(self, b: Boundary) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`scan`'s boundary pixels (K, 2) and found flags (K,) from a scan ``b`` of K rays: the
        boundaries within ``edge_margin_px`` of the robot's body or ``rim_margin_px`` of the rim dropped."""
        lo, hi = self._scan_band_px
        with np.errstate(invalid="ignore"):
            found = b.found & (b.radius_px >= lo) & (b.radius_px <= hi)
        uv = np.where(found[:, None], b.pixels_uv, np.nan)
        return uv, found

    def beside_nearer(
        self, boundary_uv: np.ndarray, found: np.ndarray, *, window_px: float, jump_px: float
    ) -> np.ndarray:
        """Rays (R,) whose boundary lies beside a much nearer boundary: occlusion edges.

        A tracking window at such a point straddles the silhouette of a nearer obstacle, whose
        image moves with another parallax: the window's T-junction is no physical point. Ray k is
        flagged when a ray within the window's angular half-width has a boundary more than
        ``jump_px`` nearer the centre.
        """
        return _beside_nearer(self.camera, boundary_uv, found, window_px, jump_px)

    def before(self, t_s: float) -> FrameRecord | None:
        """The newest stored record, other than the latest, with ``t <= t_s``; None if there is none."""
        for rec in reversed(list(self.records)[:-1]):
            if rec.t <= t_s + 1e-9:
                return rec
        return None


def _beside_nearer_numpy(
    camera: HyperbolicMirror, boundary_uv: np.ndarray, found: np.ndarray, window_px: float, jump_px: float
) -> np.ndarray:
    """:meth:`FrontEnd.beside_nearer` in numpy: the nearest boundary beside each ray by circular range minima."""
    r = np.hypot(boundary_uv[:, 0] - camera.cx, boundary_uv[:, 1] - camera.cy)
    r = np.where(found, r, camera.floor_r_max_px)  # no boundary: free to the floor's end
    n = r.size
    half = window_rays(r, window_px, n)
    i = np.arange(n)
    both = circular_range_min(r, np.concatenate([i + 1, i - half]), np.concatenate([half, half]))
    near = np.minimum(both[:n], both[n:])  # the rays after and before each ray
    return found & (r - near > jump_px)


def _rescan_moved_numpy(
    dist: np.ndarray, moved: np.ndarray, thresholds: np.ndarray, p: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The codes ``dist`` (R, S) uint8 with the ``moved`` (R, S) samples set to the largest code (a copy),
    and the rays (K,) with a moved sample, the first sample of each one's first run of ``p`` codes at or
    over its threshold (``thresholds`` (R,) uint8; 0 where none) (K,) and whether it has one (K,):
    :func:`probdet.floor.scan_boundary` of the changed rays, before their radii."""
    changed = np.flatnonzero(moved.any(axis=1))
    out = np.where(moved, np.uint8(255), dist)
    return out, changed, *first_runs(out[changed] >= thresholds[changed, None], p)


# the kernels' one dispatch point (probdet._jit): the compiled twin with Numba, else the numpy form
_beside_nearer = twin(_frontend_compiled.beside_nearer, _beside_nearer_numpy)
_rescan_moved = twin(_frontend_compiled.rescan_moved, _rescan_moved_numpy)
