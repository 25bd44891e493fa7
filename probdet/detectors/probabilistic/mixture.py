"""Depth mixtures: the measurement noise of a tracking window that straddles two surfaces.

A boundary point's Lucas-Kanade window covers the rays within its half-width. Where a ray beside it
meets a nearer surface (a static object's silhouette, a person's body), the window there shows that
surface, which stands in front of the track's own floor contact, and the tracked pixel follows a
mixture of two image motions. The model's measurement noise (``noise.py``: the mirror Jacobian of a
pixel error that is the tracker's own) does not hold that error; the chi-square gate then reads the
mixture as motion.

Under the robot's own motion a static surface at floor range ``r`` moves in the image by the bearing
change of its floor contact; two depths at one bearing move apart by the parallax
``dphi(r_near) - dphi(r_own)`` (rotation moves every depth alike: none). A tracked pixel at image
radius ``rho`` that follows a weighted mean of the motions in its window is off the static
prediction of its own depth by a fraction of ``rho (dphi(r_k) - dphi(r_own))`` across the ray, for
each covered ray ``k`` whose contact is nearer; a ray whose contact is farther shows floor at the
track's image radius, which moves with the track's own depth. With the window's rays weighted alike,
the second moment of that error is the mean over the covered rays of the squared parallax of the
nearer ones: for two depths, the fraction ``f`` of the window on the nearer surface times the
squared parallax. That variance, across the ray in the image, is added to the measurement's pixel
noise and mapped to the floor through the mirror Jacobian. A window on one depth gets nothing; a
person, whose image motion is its own and large, still fails the static model's gate.
"""

from __future__ import annotations

import numpy as np

from probdet._jit import twin
from probdet.camera import HyperbolicMirror
from probdet.detectors.frontend import FrameRecord
from probdet.detectors.probabilistic import _mixture_compiled
from probdet.detectors.probabilistic.params import ProbParams
from probdet.detectors.probabilistic.tracks import ray_of
from probdet.floor import window_rays
from probdet.mat2 import inv2, outer2, sandwich2
from probdet.odometry import apply_eq12

__all__ = [
    "image_bearing_change",
    "ray_bearing_change",
    "mixture_pixel_covariance",
    "mixture_floor_covariance",
    "depth_mixture_noise",
]


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def image_bearing_change(camera: HyperbolicMirror, points_m: np.ndarray, motion: np.ndarray) -> np.ndarray:
    """Change (N,) [rad] of the image bearing of static floor points ``points_m`` (N, 2) [m] over the
    odometry step ``motion`` (3,) (eq. 12); NaN where a point is not imaged before or after."""
    c = np.array([camera.cx, camera.cy])
    uv0 = camera.project(points_m) - c
    uv1 = camera.project(apply_eq12(points_m, motion)) - c
    return _wrap(np.arctan2(uv1[:, 1], uv1[:, 0]) - np.arctan2(uv0[:, 1], uv0[:, 0]))


def ray_bearing_change(camera: HyperbolicMirror, from_uv: np.ndarray, to_uv: np.ndarray, n_rays: int) -> np.ndarray:
    """Measured image-bearing change (R,) [rad] on each of ``n_rays`` rays: that of the tracked pixels
    ``from_uv`` (K, 2) -> ``to_uv`` (K, 2) [px] on their nearest ray (NaN where none; of several on
    one ray, the last)."""
    out = np.full(n_rays, np.nan)
    a0 = np.arctan2(from_uv[:, 1] - camera.cy, from_uv[:, 0] - camera.cx)
    a1 = np.arctan2(to_uv[:, 1] - camera.cy, to_uv[:, 0] - camera.cx)
    d = _wrap(a1 - a0)
    fine = np.isfinite(d)
    out[ray_of(camera, from_uv[fine], n_rays)] = d[fine]
    return out


def mixture_pixel_covariance(
    camera: HyperbolicMirror,
    pixels_uv: np.ndarray,
    points_m: np.ndarray,
    contacts_m: np.ndarray,
    found: np.ndarray,
    motion: np.ndarray,
    *,
    window_px: float | np.ndarray,
    contact_bearing_change: np.ndarray | None = None,
    own_bearing_change: np.ndarray | None = None,
) -> np.ndarray:
    """Pixel covariance (N, 2, 2) [px^2] of the depth mixture in each tracking window.

    Parameters
    ----------
    camera : HyperbolicMirror
    pixels_uv : ndarray, shape (N, 2)
        The windows' centres in the image they are tracked from [px].
    points_m : ndarray, shape (N, 2)
        The tracks' floor points in that frame's robot frame [m].
    contacts_m : ndarray, shape (R, 2)
        Each ray's boundary contact on the floor in the same frame [m] (NaN where none); rays are
        equally spaced in image bearing, ray ``k`` at ``2 pi k / R``.
    found : ndarray of bool, shape (R,)
        Whether the ray has a contact.
    motion : ndarray, shape (3,)
        The odometry step (dX, dY, dTheta) [m, m, rad].
    window_px : float or ndarray, shape (N,)
        Side of each tracking window [px].
    contact_bearing_change : ndarray, shape (R,), optional
        The measured image-bearing change of each ray's contact over the step [rad] (its own track's,
        which holds a mover's motion); NaN, or not given: that of a static contact (eq. 12).
    own_bearing_change : ndarray, shape (N,), optional
        The image-bearing change [rad] a model predicts for each track's own surface (the moving
        model's, say); not given: that of a static floor point at ``points_m``.

    Returns
    -------
    ndarray, shape (N, 2, 2)
        ``v t t^T`` with ``t`` the image direction across the ray at each pixel and ``v`` the mean,
        over the rays the window covers (its own nearest ray and :func:`probdet.floor.window_rays` on
        each side, at most ``R / 2 - 1``), of the squared parallax [px^2] of those whose contact is
        nearer than the track's (zero where a pixel or point is not finite).
    """
    n_rays = contacts_m.shape[0]
    n = pixels_uv.shape[0]
    out = np.zeros((n, 2, 2))
    x = pixels_uv[:, 0] - camera.cx
    y = pixels_uv[:, 1] - camera.cy
    rho = np.hypot(x, y)
    mount = np.asarray(camera.mount, dtype=float)
    r_own = np.hypot(points_m[:, 0] - mount[0], points_m[:, 1] - mount[1])
    if own_bearing_change is not None:
        d_own = np.asarray(own_bearing_change, dtype=float)
    else:
        d_own = image_bearing_change(camera, points_m, motion) if n else np.zeros(0)
    usable = np.isfinite(rho) & (rho > 0) & np.isfinite(r_own) & np.isfinite(d_own)
    if not usable.any() or not found.any():
        return out
    reach = np.minimum(window_rays(rho, window_px, n_rays), n_rays // 2 - 1)  # covered rays on each side
    reach = np.where(usable, reach, 0).astype(np.int64)
    k0 = np.where(usable, ray_of(camera, pixels_uv, n_rays), 0).astype(np.int64)
    has = found & np.isfinite(contacts_m[:, 0])
    r_c = np.full(n_rays, np.inf)
    d_c = np.zeros(n_rays)
    if has.any():
        r_c[has] = np.hypot(contacts_m[has, 0] - mount[0], contacts_m[has, 1] - mount[1])
        d_c[has] = image_bearing_change(camera, contacts_m[has], motion)
    if contact_bearing_change is not None:
        d_c = np.where(np.isfinite(contact_bearing_change), contact_bearing_change, d_c)
    has &= np.isfinite(d_c)
    v = _mixture_variance(
        np.where(usable, rho, 0.0), k0, reach, np.where(usable, r_own, 0.0), np.where(usable, d_own, 0.0), usable,
        has, r_c, d_c,
    )  # fmt: skip
    t = np.stack([-y, x], axis=1) / np.where(usable, rho, 1.0)[:, None]
    out[usable] = v[usable, None, None] * outer2(t[usable])
    return out


def mixture_floor_covariance(
    camera: HyperbolicMirror,
    z_m: np.ndarray,
    pixels_uv: np.ndarray,
    points_m: np.ndarray,
    contacts_m: np.ndarray,
    found: np.ndarray,
    motion: np.ndarray,
    *,
    window_px: float | np.ndarray,
    scale: float = 1.0,
    contact_bearing_change: np.ndarray | None = None,
    own_bearing_change: np.ndarray | None = None,
) -> np.ndarray:
    """Floor covariance (N, 2, 2) [m^2] of the depth mixture of measurements ``z_m`` (N, 2) [m].

        :func:`mixture_pixel_covariance` of the windows at ``pixels_uv`` (N, 2) [px] on tracks at
        ``points_m`` (N, 2) [m] beside the contacts ``contacts_m`` (R, 2) [m] (``found`` (R,), measured
    bearing changes ``contact_bearing_change`` (R,) [rad] where given; the tracks' own predicted ones
    ``own_bearing_change`` (N,) [rad] where given), times
        ``scale``, mapped through the inverse mirror Jacobian at the measurements: ``J^-1 S J^-T``.
    """
    S = mixture_pixel_covariance(
        camera,
        pixels_uv,
        points_m,
        contacts_m,
        found,
        motion,
        window_px=window_px,
        contact_bearing_change=contact_bearing_change,
        own_bearing_change=own_bearing_change,
    )
    if z_m.shape[0] == 0:
        return S
    C = sandwich2(inv2(camera.jacobian(z_m)), scale * S)
    return np.where(np.isfinite(C), C, 0.0)


def depth_mixture_noise(
    camera: HyperbolicMirror,
    params: ProbParams,
    R: np.ndarray,
    points_m: np.ndarray,
    z: np.ndarray,
    ok: np.ndarray,
    from_uv: np.ndarray,
    tracked_uv: np.ndarray,
    rim: np.ndarray,
    prev: FrameRecord,
    motion: np.ndarray,
) -> np.ndarray:
    """Measurement covariance (L, 2, 2) [m^2]: ``R`` (L, 2, 2) plus the depth mixture of each window.

    The tracks at ``points_m`` (L, 2) [m] (the previous frame's robot frame) were followed from
    ``from_uv`` to ``tracked_uv`` (L, 2) [px] and measured at ``z`` (L, 2) [m] where ``ok`` (L,);
    ``rim`` (L,) marks the rim window, ``prev`` holds the previous frame's contacts, ``motion`` (3,)
    the odometry step. With ``depth_mixture_measured`` the nearer surfaces move as their own tracks
    measured them (a person's motion; the odometry's own error), else as static contacts. Scaled by
    ``depth_mixture``.
    """
    out = R.copy()
    m = params.measurement
    seen = None
    if m.depth_mixture_measured:
        seen = ray_bearing_change(camera, from_uv[ok], tracked_uv[ok], params.floor.n_rays)
    windows = np.where(rim[ok], params.tracks.rim_window_px, params.lk.window_px)
    out[ok] += mixture_floor_covariance(
        camera,
        z[ok],
        from_uv[ok],
        points_m[ok],
        prev.points_m,
        prev.found,
        motion,
        window_px=windows,
        scale=m.depth_mixture,
        contact_bearing_change=seen,
    )
    return out


def _mixture_variance_numpy(
    rho: np.ndarray,
    k0: np.ndarray,
    reach: np.ndarray,
    r_own: np.ndarray,
    d_own: np.ndarray,
    usable: np.ndarray,
    has: np.ndarray,
    r_c: np.ndarray,
    d_c: np.ndarray,
) -> np.ndarray:
    """Mean (N,) [px^2] over the rays ``k0 - reach .. k0 + reach`` of each window (N,) of the squared
    across-ray parallax ``rho (d_c - d_own)`` of the contacts nearer than ``r_own`` (N,) [m], where
    ``usable`` (N,); ``has``, ``r_c`` [m], ``d_c`` [rad] (R,) per ray (0 where not usable)."""
    n_rays = r_c.shape[0]
    K = int(reach.max()) if reach.size else 0
    offsets = np.arange(-K, K + 1)
    idx = (k0[:, None] + offsets[None]) % n_rays  # (N, 2K+1)
    covered = usable[:, None] & (np.abs(offsets)[None] <= reach[:, None])
    nearer = covered & has[idx] & (r_c[idx] < r_own[:, None] * (1.0 - 1e-9))
    e = np.where(nearer, rho[:, None] * _wrap(d_c[idx] - d_own[:, None]), 0.0)
    return np.where(usable, (e * e).sum(1) / (2 * reach + 1), 0.0)


# the kernel's one dispatch point (probdet._jit): the compiled twin with Numba, else the numpy form
_mixture_variance = twin(_mixture_compiled.mixture_variance, _mixture_variance_numpy)
