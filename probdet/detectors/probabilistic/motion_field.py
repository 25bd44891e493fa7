"""The image motion field of a static floor around each tracked point, and what it does to Lucas-Kanade.

A static floor point at ``p`` [m] in the robot frame moves to ``p' = R p + d`` (eq. 12), so in the
image the motion near its pixel ``x`` is, to first order, ``d_c + A (x' - x)`` with
``A = J(p') R J(p)^-1 - I`` (``J`` the mirror's d(u, v)/d(X, Y), eq. 10). A turn in place rotates
the whole image about the mirror axis: then ``A = R - I`` at every pixel and height. Translation-only
Lucas-Kanade follows the window's gradient-weighted centroid in such a field, not its centre
(:func:`probdet.tracking.affine_bias`); :func:`centre_motion` takes that term out of its output.
"""

from __future__ import annotations

import numpy as np

from probdet.camera import HyperbolicMirror
from probdet.detectors.probabilistic.noise import odometry_covariance
from probdet.detectors.probabilistic.params import ProbParams
from probdet.filters import chi2_threshold
from probdet.mat2 import inv2
from probdet.odometry import apply_eq12
from probdet.tracking import Track, affine_bias, window_moments

__all__ = ["static_field", "centre_term_taken", "turn_is_significant", "centre_motion"]

_NEGLIGIBLE_PX = 0.01  # a correction that can be no larger than this is not computed [px]


def static_field(camera: HyperbolicMirror, points_m: np.ndarray, motion: np.ndarray) -> np.ndarray:
    """``A`` (N, 2, 2) [1]: the derivative of a static floor's image displacement at floor points (N, 2) [m].

    ``motion`` (3,) is the eq. 12 step (dX [m], dY [m], dTheta [rad]). NaN rows where a point or its
    prediction has no pixel.

    Examples
    --------
    >>> from probdet.camera import HyperbolicMirror
    >>> cam = HyperbolicMirror(b=0.0234, c=0.0365, f=320.0, Z=-1.1, cx=160.0, cy=120.0, r_min_px=25.0, r_max_px=117.0)
    >>> A = static_field(cam, np.array([[1.0, 0.5]]), np.array([0.0, 0.0, 0.02]))
    >>> bool(np.allclose(A[0], [[np.cos(0.02) - 1, -np.sin(0.02)], [np.sin(0.02), np.cos(0.02) - 1]]))
    True
    """
    c, s = np.cos(float(motion[2])), np.sin(float(motion[2]))
    R = np.array([[c, -s], [s, c]])
    J0 = camera.jacobian(points_m)
    J1 = camera.jacobian(apply_eq12(points_m, motion))
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        return J1 @ R @ inv2(J0) - np.eye(2)


def centre_term_taken(motion: np.ndarray, params: ProbParams) -> bool:
    """Whether :func:`centre_motion` takes the centroid term out for the eq. 12 step ``motion`` (3,) [m, m, rad]:
    always with ``centre_motion: floor``, never with ``off``; with ``turn`` where the turn moves a window's
    centroid by at least a negligible amount and is more than the odometry's heading noise explains."""
    mode = params.tracks.centre_motion
    if mode == "off":
        return False
    if mode == "floor":
        return True
    # the term is at most |A| sqrt(2) half the window, |A| = 2 |sin(dTheta / 2)| sqrt(2) for a turn
    largest_px = 2.0 * abs(np.sin(0.5 * float(motion[2]))) * params.lk.window_px
    return largest_px >= _NEGLIGIBLE_PX and turn_is_significant(motion, params)


def turn_is_significant(motion: np.ndarray, params: ProbParams) -> bool:
    """Whether the eq. 12 step ``motion`` (3,) [m, m, rad] turns by more than the odometry's noise explains.

    The step's rotation against its 1-sigma ``sigma_theta`` from the odometry model
    (:func:`probdet.detectors.probabilistic.noise.odometry_covariance`): significant when
    ``dTheta^2 > chi2.ppf(confidence, 1) sigma_theta^2`` at ``params.tracks.centre_motion_confidence``;
    always with confidence 0 or without odometry noise.

    Examples
    --------
    >>> p = ProbParams()
    >>> turn_is_significant(np.array([0.03, 0.0, 0.0007]), p), turn_is_significant(np.array([0.0, 0.0, 0.015]), p)
    (False, True)
    """
    confidence = params.tracks.centre_motion_confidence
    var = float(odometry_covariance(motion, params)[2, 2])
    if confidence == 0.0 or not var > 0.0:
        return True
    return float(motion[2]) ** 2 > chi2_threshold(confidence, 1) * var


def centre_motion(
    tr: Track,
    camera: HyperbolicMirror,
    gray0: np.ndarray,
    pixels_uv: np.ndarray,
    points_m: np.ndarray,
    motion: np.ndarray,
    rim: np.ndarray,
    tensor: np.ndarray,
    params: ProbParams,
) -> Track:
    """``tr`` with each tracked pixel moved by minus the affine term of its window in the static field.

    ``params.tracks.centre_motion`` says of which step: ``"turn"`` the step's rotation alone (about the
    mirror axis a rotation of the image, exact for points at any height), ``"floor"`` the whole step
    with every pixel of the window on the floor. A ``"turn"`` is taken out only when the step's rotation
    differs from none at ``params.tracks.centre_motion_confidence`` under the odometry's noise model
    (:func:`turn_is_significant`): on a straight drive the odometry's heading noise turns no image.

    Parameters
    ----------
    tr : Track
        Lucas-Kanade's result for the windows centred at ``pixels_uv`` (K, 2) [px] of ``gray0``.
    points_m : ndarray, shape (K, 2)
        Their floor points [m] (the static field is evaluated there).
    motion : ndarray, shape (3,)
        The eq. 12 step [m, m, rad].
    rim : ndarray of bool, shape (K,)
        Points tracked with the rim window (``tracks.at_rim``).
    tensor : ndarray, shape (K, 3)
        Their windows' gradient matrices (``tracks.window_tensors``).

    Returns
    -------
    Track
        The same validity and forward-backward errors; pixels of the windows' centres [px].
    """
    turn_only = params.tracks.centre_motion != "floor"
    if not tr.valid.any() or not centre_term_taken(motion, params):
        return tr
    ok = tr.valid
    side = np.where(rim[ok], params.tracks.rim_window_px, params.lk.window_px)
    moments = window_moments(gray0, pixels_uv[ok], side)
    # a turn's field is the same at every height; a translation's only on the floor, and the gradient
    # energy of a boundary window is mostly on the object above it
    step = np.array([0.0, 0.0, float(motion[2])]) if turn_only else motion
    field = static_field(camera, points_m[ok], step)
    uv = tr.pixels_uv.copy()
    uv[ok] -= affine_bias(tensor[ok], moments, field, side / 2.0)
    return Track(uv, tr.valid, tr.fb_error_px)
