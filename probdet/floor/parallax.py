"""The floor's own motion: a ray sample that does not show the floor it showed a frame ago is not floor.

Between two frames the odometry says how the floor moved relative to the robot (paper eq. 12), and
the mirror (eq. 10) says where each floor point was imaged: every ray sample of the current frame,
read as a floor point, has a predicted pixel in the previous frame. On the floor the two agree up to
noise, the error of that prediction and a change of light. What fails is what covers or uncovers
floor: a person who passes over it, and, while the robot moves, anything standing above the floor,
whose image moves with another parallax (as in inverse-perspective obstacle detection). This is a
floor model per position, the previous frame's: eq. 9 asks whether a colour is one of the floor's
colours anywhere, so a person in the colour of one part of a patterned or glossy floor passes as
floor over the other parts; this test sees them there. :func:`floor_motion_nonfloor` is the test: one
compiled (or vectorised numpy) pass over the ray grid's samples for the residuals, one for the gate and
the light.

Two stages:

1. The grey level: ``e = g_t(u) - k g_{t-1}(u')`` (``k`` the global gain between the frames) has
   variance ``2 s_n^2 + |grad g|^2 (a_0^2 + (a_1 d)^2)``: the image noise ``s_n``, estimated per
   frame from the flat samples before the colour boundary (robustly: the median), and the
   prediction's error in pixels (``a_0``, plus ``a_1`` of the predicted image motion ``d``: odometry
   and interpolation errors grow with it, as the static tracks' motion jitter does) turned into grey
   levels by the image gradient. A sample whose ``e^2`` passes the chi-square gate fails.
2. The light: a failing sample whose colour keeps the previous colour's direction and is darker, or
   at most ``light_ratio_max`` brighter, is floor under other light (a shadow's edge, flicker, a
   texture seen a fraction of a pixel off, which the floors of rooms have mostly in brightness).

What it cannot see: an object whose colour has the direction of the floor's under it (a grey coat on
a grey floor, unless much brighter), and the inside of a uniform object, which looks the same in
both frames: a moving person fails at their leading and trailing edges. The trailing edge is floor
the person uncovered, so the first failing sample on a ray can lie up to a frame's displacement
nearer than the person (a "ghost"); where a strong shadow leaves the floor, the floor brightens
beyond ``light_ratio_max`` and fails.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.stats import chi2

from probdet._camera_numpy import _project_mirror
from probdet._jit import twin
from probdet.camera import HyperbolicMirror
from probdet.floor import _parallax_compiled
from probdet.floor.boundary import RayGrid

__all__ = ["FloorMotion", "floor_motion_nonfloor", "floor_residuals", "image_noise_variance", "bilinear"]

_CHI2_1_MEDIAN = 0.454936  # median of a chi-square variable of one degree of freedom
_MIN_NOISE = 0.5  # the image noise is at least this [grey levels] (quantisation)
_MIN_SAMPLES = 200  # fewer floor samples to estimate the noise from: assume the minimum
_DARKEST = 0.05  # a change of light keeps at least this share of the floor's brightness [1]
_SHADE_GATE = float(chi2.ppf(0.999, 2))  # the colour across the previous one, in noise units squared [1]


@dataclass(frozen=True, slots=True)
class FloorMotion:
    """The ray grid's samples read as floor points, for :func:`floor_motion_nonfloor`.

    Attributes
    ----------
    points_m : ndarray, shape (R, S, 2)
        Floor point of each ray sample in the robot frame [m] (NaN where the sample sees no floor).
    lo_px, hi_px : float
        Image radii [px] within which a previous frame's pixel is read (the usable floor annulus,
        less a pixel at each edge for the interpolation).
    """

    points_m: np.ndarray
    lo_px: float
    hi_px: float

    @classmethod
    def build(cls, camera: HyperbolicMirror, grid: RayGrid) -> FloorMotion:
        """The floor points of ``grid``'s samples through ``camera``."""
        uv = np.stack([grid.map_u, grid.map_v], axis=-1).reshape(-1, 2).astype(float)
        pts = camera.floor_point(uv).points_robot_m.reshape(grid.map_u.shape + (2,))
        return cls(points_m=pts, lo_px=float(camera.r_min_px) + 1.0, hi_px=float(camera.floor_r_max_px) - 1.0)


def floor_motion_nonfloor(
    fm: FloorMotion,
    camera: HyperbolicMirror,
    grid: RayGrid,
    prev_bgr: np.ndarray,
    bgr: np.ndarray,
    prev_gray: np.ndarray,
    gray: np.ndarray,
    motion: np.ndarray,
    floor_until: np.ndarray,
    *,
    threshold: float,
    align_px: float = 0.3,
    align_frac: float = 0.05,
    gain: float = 1.0,
    light_ratio_max: float = 1.25,
    ray_step: int = 1,
    sample_step: int = 1,
) -> np.ndarray:
    """Ray samples (R, S) whose grey level does not follow the floor's motion since the previous frame.

    Parameters
    ----------
    fm : FloorMotion
        The grid's floor points (:meth:`FloorMotion.build`).
    camera : HyperbolicMirror
    grid : RayGrid
    prev_bgr, bgr : ndarray, shape (H, W, 3), uint8
        The previous and the current colour image.
    prev_gray, gray : ndarray, shape (H, W), uint8
        Their grey images.
    motion : ndarray, shape (3,)
        (dX [m], dY [m], dTheta [rad]) of eq. 12 from the previous frame to this one
        (:func:`probdet.odometry.relative_motion`).
    floor_until : ndarray of int, shape (R,)
        Per ray, the index of the first sample the colour test calls a boundary (S where none): only
        the samples before it are tested (the others cannot move the ray's first boundary nearer),
        and they estimate the image noise.
    threshold : float
        Squared normalised residual beyond which a sample is not floor (a chi-square quantile of
        one degree of freedom) [1].
    align_px, align_frac : float
        The prediction's error [px]: ``align_px`` and ``align_frac`` of the predicted image motion, in
        quadrature.
    gain : float
        The global gain from the previous frame to this one [1].
    light_ratio_max : float
        The most a change of light may brighten a sample between the frames and leave it floor [1]
        (darkening of any depth is a shadow's edge).
    ray_step : int
        Test every ``ray_step``-th ray, then the untested rays within ``ray_step - 1`` of one with a
        failing sample: an object spanning ``ray_step`` rays or more holds a tested ray, and its other
        rays are tested where that one fails. 1: every ray. The image noise comes from the first pass's
        rays (every ``ray_step``-th).
    sample_step : int
        Test every ``sample_step``-th sample of each tested ray (from its first), then the untested
        samples within ``sample_step - 1`` of a failing one: every run of at least ``sample_step``
        failing samples on a tested ray holds a tested one, and each of its samples lies within
        ``sample_step - 1`` of it, so such a run is found whole (a step up to the scan's run length
        ``p`` finds every run that can make a boundary by itself); what is missed is a shorter run
        between passing tested samples. With ``ray_step`` > 1 the rays beside a ray are tested only
        where a tested sample of it fails, so a ray whose only failures are such short runs does not
        bring in its neighbours (the full samples would). The image noise comes from the first
        pass's samples. 1: every sample.

    Returns
    -------
    ndarray of bool, shape (R, S)
        True where a tested sample is not floor; False where it is, where it was not tested, or where
        the previous frame did not image its floor point (outside the annulus, or no floor point).
    """
    if not 1 <= ray_step <= 16 or not 1 <= sample_step <= 16:
        raise ValueError(f"ray_step={ray_step} and sample_step={sample_step} must be in 1 .. 16")
    R, S = grid.map_u.shape
    out = np.zeros((R, S), dtype=bool)
    until = np.ascontiguousarray(floor_until, dtype=np.intp)
    args = (np.asarray(motion, dtype=float), _mirror_constants(camera), fm.lo_px, fm.hi_px, gray, prev_gray,
            float(gain), float(align_px), float(align_frac))  # fmt: skip
    tested = np.zeros(R, dtype=bool)
    tested[::ray_step] = True
    first = np.flatnonzero(tested)
    res = _residuals(fm.points_m, until, first, int(sample_step), grid.map_u, grid.map_v, *args)
    if res[0].size == 0:
        return out
    noise_var = 2.0 * _noise2(res[3], res[4])  # one noise for every ray: the image's
    mark = (grid.map_u, grid.map_v, bgr, prev_bgr, float(gain), noise_var, float(threshold), float(light_ratio_max),
            _DARKEST, _SHADE_GATE)  # fmt: skip
    _mark(*res, *mark, out)
    if ray_step > 1:  # the rays within a step of a failing one
        hit = first[out[first].any(axis=1)]
        near = np.unique((hit[:, None] + np.arange(1 - ray_step, ray_step)[None, :]) % R)
        near = near[~tested[near]]
        if near.size:
            _mark(*_residuals(fm.points_m, until, near, int(sample_step), grid.map_u, grid.map_v, *args), *mark, out)
    if sample_step > 1:  # the untested samples within a step of a failing one (all failing ones are tested)
        rows, cols = _beside_failing(out, until, int(sample_step))
        if rows.size:
            _mark(*_pair_residuals(fm.points_m, rows, cols, grid.map_u, grid.map_v, *args), *mark, out)
    return out


def floor_residuals(
    fm: FloorMotion,
    camera: HyperbolicMirror,
    grid: RayGrid,
    prev_gray: np.ndarray,
    gray: np.ndarray,
    motion: np.ndarray,
    floor_until: np.ndarray,
    rays: np.ndarray,
    *,
    sample_step: int = 1,
    gain: float = 1.0,
    align_px: float = 0.3,
    align_frac: float = 0.05,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The grey residuals of :func:`floor_motion_nonfloor` on the samples before ``floor_until`` (R,) of
    ``rays`` (K,) (every ``sample_step``-th): their ray and sample indices (M,), previous pixels (M, 2)
    [px], residuals ``e = g_t(u) - k g_{t-1}(u')`` (M,) [grey levels] and the prediction's error (M,)
    [grey levels^2], for the step ``motion`` (3,) [m, m, rad]; the compiled kernel where there is one."""
    args = (np.asarray(motion, dtype=float), _mirror_constants(camera), fm.lo_px, fm.hi_px, gray, prev_gray,
            float(gain), float(align_px), float(align_frac))  # fmt: skip
    until = np.ascontiguousarray(floor_until, dtype=np.intp)
    rays = np.ascontiguousarray(rays, dtype=np.intp)
    return _residuals(fm.points_m, until, rays, int(sample_step), grid.map_u, grid.map_v, *args)


def image_noise_variance(e: np.ndarray, spread2: np.ndarray) -> float:
    """The image noise's variance ``s_n^2`` [grey levels^2] from :func:`floor_residuals`' residuals ``e`` (M,)
    and prediction errors ``spread2`` (M,): as the floor-motion test estimates it (flat samples, robustly)."""
    return _noise2(e, spread2)


def _beside_failing_numpy(out: np.ndarray, floor_until: np.ndarray, step: int) -> tuple[np.ndarray, np.ndarray]:
    """The ray and sample indices (N,) of the untested samples within ``step - 1`` of a failing one.

    ``out`` (R, S) holds the failing samples, all tested (every ``step``-th sample of a ray, from its
    first); only samples before ``floor_until`` (R,) count. In (ray, sample) order, each once.
    """
    S = out.shape[1]
    rows, cols = np.nonzero(out)
    offsets = np.array([d for d in range(1 - step, step) if d % step], dtype=np.intp)
    rows = np.repeat(rows, offsets.size)
    cols = (cols[:, None] + offsets[None, :]).ravel()
    keep = (cols >= 0) & (cols < np.minimum(floor_until[rows], S))
    flat = np.unique(rows[keep] * S + cols[keep])
    return flat // S, flat % S


def _mirror_constants(camera: HyperbolicMirror) -> np.ndarray:
    """(mount_x, mount_y, Z, b, c, f, cx, cy) of ``camera``, what eq. 10's kernel takes, (8,) float64."""
    return np.array(
        [camera.mount_x, camera.mount_y, camera.Z, camera.b, camera.c, camera.f, camera.cx, camera.cy], dtype=float
    )


def _corners(img: np.ndarray, uv: np.ndarray) -> tuple[np.ndarray, ...]:
    """The four pixels around each of ``uv`` (N, 2) [px] in ``img`` (clamped to the image), float64,
    and the fractional offsets ``a`` (along u) and ``b`` (along v) (N,): (q00, q01, q10, q11, a, b)."""
    h, w = img.shape[:2]
    u = np.clip(uv[:, 0], 0.0, w - 1.0)
    v = np.clip(uv[:, 1], 0.0, h - 1.0)
    u0 = np.minimum(np.floor(u).astype(np.intp), w - 2)
    v0 = np.minimum(np.floor(v).astype(np.intp), h - 2)
    q = [img[v0 + dv, u0 + du].astype(np.float64) for dv in (0, 1) for du in (0, 1)]  # gathered, then widened
    return (*q, u - u0, v - v0)


def bilinear(img: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Bilinear samples of ``img`` (H, W) or (H, W, C) at pixels ``uv`` (N, 2) [px], (N,) or (N, C) float64.

    Coordinates are clamped to the image (the border replicated); pixel (u, v) is column u, row v.
    Exact weights, unlike ``cv2.remap``'s 1/32-pixel ones, so that the numpy form and the compiled
    twin of :func:`floor_motion_nonfloor` agree to rounding.
    """
    q00, q01, q10, q11, a, b = _corners(img, uv)
    if img.ndim == 3:
        a, b = a[:, None], b[:, None]
    top, bottom = q00 + (q01 - q00) * a, q10 + (q11 - q10) * a
    return top + (bottom - top) * b


def _residuals_numpy(
    points_m: np.ndarray,
    floor_until: np.ndarray,
    rays: np.ndarray,
    step: int,
    map_u: np.ndarray,
    map_v: np.ndarray,
    motion: np.ndarray,
    mirror: np.ndarray,
    lo_px: float,
    hi_px: float,
    gray: np.ndarray,
    prev_gray: np.ndarray,
    gain: float,
    align_px: float,
    align_frac: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The grey residual of every tested sample: the per-sample kernel of :func:`floor_motion_nonfloor`.

    Tested are the samples before ``floor_until`` (R,) on each of ``rays`` (K,) (ray indices,
    increasing), every ``step``-th from the ray's first; :func:`_pair_residuals_numpy` for them (its
    arrays, in (ray, sample) order).
    """
    S = map_u.shape[1]
    j = np.arange(S)[None, :]
    sub, cols = np.nonzero((j < floor_until[rays, None]) & (j % step == 0))
    return _pair_residuals_numpy(
        points_m, rays[sub], cols, map_u, map_v, motion, mirror, lo_px, hi_px, gray, prev_gray, gain, align_px,
        align_frac,
    )  # fmt: skip


def _pair_residuals_numpy(
    points_m: np.ndarray,
    rows: np.ndarray,
    cols: np.ndarray,
    map_u: np.ndarray,
    map_v: np.ndarray,
    motion: np.ndarray,
    mirror: np.ndarray,
    lo_px: float,
    hi_px: float,
    gray: np.ndarray,
    prev_gray: np.ndarray,
    gain: float,
    align_px: float,
    align_frac: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The grey residuals of the samples (``rows``, ``cols``) (N,) (ray and sample indices).

    Tested are those whose floor point (``points_m`` (R, S, 2) [m]) the previous frame imaged within
    ``lo_px .. hi_px`` of the centre. Returns their ray and sample indices (M,), their previous
    pixels (M, 2) [px], ``e = g_t(u) - k g_{t-1}(u')`` (M,) and the prediction's error in grey levels
    squared, ``|grad g|^2 (a_0^2 + (a_1 d)^2)`` (M,), with the gradient of the bilinear interpolant of
    ``k g_{t-1}`` at ``u'`` (what a shift of the prediction changes). ``mirror`` is
    :func:`_mirror_constants`; ``gray``, ``prev_gray`` (H, W) uint8, ``gain`` ``k``.
    """
    rows, cols = np.asarray(rows, dtype=np.intp), np.asarray(cols, dtype=np.intp)
    finite = np.isfinite(points_m[rows, cols, 0])
    rows, cols = rows[finite], cols[finite]
    dx, dy, dth = (float(v) for v in motion)
    c, s = np.cos(dth), np.sin(dth)
    x1 = points_m[rows, cols, 0] - dx  # eq. 12 inverted: X_{t-1} = R(-dTheta) (X_t - d)
    y1 = points_m[rows, cols, 1] - dy
    mx, my, Z, b, cc, f, cx, cy = (float(v) for v in mirror)
    mirror_pts = np.stack([c * x1 + s * y1 - mx, -s * x1 + c * y1 - my, np.full(x1.shape, Z)], axis=1)
    uv0 = _project_mirror(mirror_pts, b, cc, f, cx, cy)  # eq. 10
    with np.errstate(invalid="ignore"):
        q = (uv0[:, 0] - cx) ** 2 + (uv0[:, 1] - cy) ** 2
        seen = (q >= lo_px * lo_px) & (q <= hi_px * hi_px)
    rows, cols, uv0 = rows[seen], cols[seen], uv0[seen]
    uv1 = np.stack([map_u[rows, cols], map_v[rows, cols]], axis=1).astype(float)
    g0, du, dv = _bilinear_slope(prev_gray, uv0)
    e = bilinear(gray, uv1) - gain * g0
    d2 = (uv1[:, 0] - uv0[:, 0]) ** 2 + (uv1[:, 1] - uv0[:, 1]) ** 2
    return rows, cols, uv0, e, gain * gain * (du * du + dv * dv) * (align_px**2 + align_frac**2 * d2)


def _bilinear_slope(img: np.ndarray, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`bilinear` of a grey image (H, W) at ``uv`` (N, 2), and its derivatives along u and v (N,)."""
    q00, q01, q10, q11, a, b = _corners(img, uv)
    top, bottom = q00 + (q01 - q00) * a, q10 + (q11 - q10) * a
    return top + (bottom - top) * b, (q01 - q00) * (1.0 - b) + (q11 - q10) * b, bottom - top


def _noise2(e: np.ndarray, spread2: np.ndarray) -> float:
    """The image noise's variance [grey levels^2] from the residuals ``e`` (N,) of the samples whose
    prediction error ``spread2`` (N,) is small (flat floor, where the noise dominates): the median of
    chi-square-1 residuals of variance ``2 s_n^2``; the quantisation floor where there are too few."""
    median, n = _flat_median(e, spread2)
    if n < _MIN_SAMPLES:
        return _MIN_NOISE**2
    return max(float(median) / _CHI2_1_MEDIAN / 2.0, _MIN_NOISE**2)


def _flat_median_numpy(e: np.ndarray, spread2: np.ndarray) -> tuple[float, int]:
    """The median of ``e^2`` over the samples (N,) with ``spread2 < 1``, and their count (0.0 when none)."""
    flat = e[spread2 < 1.0]
    return (float(np.median(flat * flat)) if flat.size else 0.0), int(flat.size)


def _mark_numpy(
    rows: np.ndarray,
    cols: np.ndarray,
    uv0: np.ndarray,
    e: np.ndarray,
    spread2: np.ndarray,
    map_u: np.ndarray,
    map_v: np.ndarray,
    bgr: np.ndarray,
    prev_bgr: np.ndarray,
    gain: float,
    noise_var: float,
    threshold: float,
    light_ratio_max: float,
    darkest: float,
    shade_gate: float,
    out: np.ndarray,
) -> None:
    """The gate and the light of :func:`floor_motion_nonfloor`: sets ``out[rows, cols]`` (R, S) where a
    tested sample (the five arrays of :func:`_residuals_numpy`, N each) is not floor.

    The residual's variance is ``noise_var + spread2`` (``noise_var`` = ``2 s_n^2``, :func:`_noise2`);
    a sample past the ``threshold`` gate fails unless its colour (``bgr`` at ``map_u, map_v``) is the previous
    colour (``gain`` times ``prev_bgr`` at ``uv0``) under another light (:func:`_light_changed`, with
    ``darkest`` and ``shade_gate``).
    """
    var = noise_var + spread2
    failed = np.flatnonzero(e * e > threshold * var)
    if failed.size:
        r, c = rows[failed], cols[failed]
        c1 = bilinear(bgr, np.stack([map_u[r, c], map_v[r, c]], axis=1).astype(float))
        c0 = bilinear(prev_bgr, uv0[failed]) * gain
        failed = failed[~_light_changed(c1, c0, var[failed], light_ratio_max, shade_gate, darkest)]
    out[rows[failed], cols[failed]] = True


# the kernels' one dispatch point (probdet._jit): the compiled twin with Numba, else the numpy form
_residuals = twin(_parallax_compiled.residuals, _residuals_numpy)
_pair_residuals = twin(_parallax_compiled.pair_residuals, _pair_residuals_numpy)
_beside_failing = twin(_parallax_compiled.beside_failing, _beside_failing_numpy)
_mark = twin(_parallax_compiled.mark, _mark_numpy)
_flat_median = twin(_parallax_compiled.flat_median, _flat_median_numpy)


def _light_changed(
    c1: np.ndarray, c0: np.ndarray, var: np.ndarray, ratio_max: float, threshold: float, darkest: float
) -> np.ndarray:
    """Samples (N,) that show the previous floor colour under another amount of light.

    A shadow's edge passing over the floor, flicker or a change of exposure scale every channel of
    the floor's colour by one factor ``k`` and keep its direction (white light). ``c1`` and ``c0``
    (N, 3) are the current colours and the previous ones at the floor's predicted pixels: the
    sample is floor under other light when ``k`` lies in ``(darkest, ratio_max]`` and the part of
    ``c1`` across ``c0`` is noise (two degrees of freedom of variance ``var`` (N,) each, under the
    chi-square quantile ``threshold``).
    """
    a, b = c1.astype(np.float64), c0.astype(np.float64)
    bb = np.maximum(np.einsum("ni,ni->n", b, b), 1.0)
    k = np.einsum("ni,ni->n", a, b) / bb
    across = np.einsum("ni,ni->n", a, a) - k * k * bb
    return (k > darkest) & (k <= ratio_max) & (across < threshold * var)
