"""Occlusion junctions: where the nearest surface along neighbouring rays changes depth.

A boundary point is the floor contact of whatever is nearest along its ray. Where a nearer surface
(a static object, a person's feet) stands beside a farther one (a wall base, an object behind), the
rays on either side of its silhouette meet the floor at two very different depths, and a tracking
window centred on the farther contact straddles the nearer surface's silhouette, whose image moves
with another parallax (or with the person): its T-junction is no physical point, and following it
reads as motion. Such a ray holds no track.

Whether two contacts are at different depths is a statistical question of the mirror's resolution:
at 3 m a pixel along the ray is a quarter of a metre of floor, at 1 m a few centimetres. The floor
range of each contact has the 1-sigma ``sigma(rho)`` of the radial floor covariance
``u^T J^-1 S_px J^-T u`` (``noise.floor_covariance``, ``u`` the bearing's unit vector). Between
adjacent rays ``m`` and ``m + 1`` the contact steps in depth when
``(rho_m - rho_(m+1))^2 / (sigma_m^2 + sigma_(m+1)^2)`` exceeds the chi-square (1 dof) gate; a
contact without a ray beside it (free to the rim) is a step too. Ray ``k`` sits beside a nearer
surface when, within the tracking window's angular half-width, such a step comes nearer going away
from ``k`` and the nearest contact there is nearer than ``k``'s by the same test. A wall seen obliquely changes its
range smoothly from ray to ray: no step, no junction, however much the range changes across the
window; a gap in the boundary (a ray without a contact between two at one depth) is none either.
"""

from __future__ import annotations

import numpy as np

from probdet.camera import HyperbolicMirror
from probdet.detectors.frontend import circular_range_min
from probdet.detectors.probabilistic.noise import floor_covariance
from probdet.floor import window_rays

__all__ = ["radial_variance", "beside_nearer_surface", "depth_jump"]


def radial_variance(
    camera: HyperbolicMirror, points_robot_m: np.ndarray, *, pixel_sigma: float, radial_sigma_px: float
) -> np.ndarray:
    """Variance (N,) [m^2] of the floor range of boundary points ``points_robot_m`` (N, 2) [m] from
    the mirror axis: the radial component of ``J^-1 S_px J^-T`` with ``S_px`` the isotropic
    ``pixel_sigma`` plus the scan's ``radial_sigma_px`` along the ray [px]."""
    rel = points_robot_m - np.asarray(camera.mount, dtype=float)
    rho = np.hypot(rel[:, 0], rel[:, 1])
    u = rel / np.maximum(rho, 1e-12)[:, None]
    C = floor_covariance(
        camera, points_robot_m, camera.project(points_robot_m), pixel_sigma=pixel_sigma, radial_sigma_px=radial_sigma_px
    )
    return np.einsum("ni,nij,nj->n", u, C, u)


def beside_nearer_surface(
    camera: HyperbolicMirror,
    boundary_uv: np.ndarray,
    points_m: np.ndarray,
    found: np.ndarray,
    *,
    window_px: float,
    pixel_sigma: float,
    radial_sigma_px: float,
    gate: float,
    no_junction: np.ndarray | None = None,
) -> np.ndarray:
    """Rays (R,) whose boundary contact lies beside a statistically nearer one: occlusion junctions.

    Parameters
    ----------
    camera : HyperbolicMirror
    boundary_uv : ndarray, shape (R, 2)
        Each ray's boundary pixel [px] (NaN where none); rays are equally spaced in bearing.
    points_m : ndarray, shape (R, 2)
        Their floor points in the robot frame [m] (NaN where none or off the floor).
    found : ndarray of bool, shape (R,)
        Whether the ray has a boundary.
    window_px : float
        Side of the tracking window [px]: the neighbours within its half-width count.
    pixel_sigma, radial_sigma_px : float
        Isotropic and extra radial 1-sigma noise of a boundary pixel [px].
    gate : float
        Chi-square (1 dof) threshold on the squared normalised range difference.
    no_junction : ndarray of bool, shape (R,), optional
        Rays whose contact makes no junction beside it. With ``occlusion_static_only`` these are the rays of
        moving points (a static occluder's silhouette slides by parallax, which reads as motion; a moving
        one's is the motion of what is there); with ``mover_occlusion`` the rays of the static ones (only a
        nearer moving contact makes the junction).

    Returns
    -------
    ndarray of bool, shape (R,)
        True where a neighbour within the window's half-width is nearer beyond the gate.
    """
    n = found.size
    ok = found & np.isfinite(points_m[:, 0])
    out = np.zeros(n, dtype=bool)
    if not ok.any():
        return out
    rel = points_m - np.asarray(camera.mount, dtype=float)
    rho = np.where(ok, np.hypot(rel[:, 0], rel[:, 1]), np.inf)  # no contact: free to the rim
    var = np.full(n, np.inf)
    var[ok] = radial_variance(camera, points_m[ok], pixel_sigma=pixel_sigma, radial_sigma_px=radial_sigma_px)
    if no_junction is not None:  # only the other rays' contacts make junctions (each ray's own is kept below)
        rho_k, rho = rho, np.where(no_junction, np.inf, rho)
    else:
        rho_k = rho
    # pair m is rays (m, m + 1): a significant step of the contact's range between them, and its direction
    nxt = np.roll(rho, -1)
    with np.errstate(invalid="ignore"):
        step = nxt - rho
        big = np.where(
            np.isfinite(step), step * step > gate * (var + np.roll(var, -1)), np.isfinite(rho) != np.isfinite(nxt)
        )
    down_right = big & (nxt < rho)  # the contact comes nearer going to higher ray numbers
    down_left = big & (rho < nxt)  # ... going to lower ray numbers
    r_px = np.hypot(boundary_uv[:, 0] - camera.cx, boundary_uv[:, 1] - camera.cy)
    r_px = np.where(ok, r_px, camera.floor_r_max_px)
    half = window_rays(r_px, window_px, n)
    i = np.arange(n)
    # ray k sees the right-hand pairs k .. k + half - 1 and the left-hand pairs k - half .. k - 1 (circular sums)
    c_right = np.concatenate([[0], np.cumsum(np.tile(down_right, 2))])
    c_left = np.concatenate([[0], np.cumsum(np.tile(down_left, 2))])
    right = c_right[i + half] - c_right[i] > 0
    lo = (i - half) % n
    left = c_left[lo + half] - c_left[lo] > 0
    both = circular_range_min(rho, np.concatenate([i + 1, i - half]), np.concatenate([half, half]))
    near = np.minimum(both[:n], both[n:])  # the nearest contact beside each ray
    rho = rho_k
    k = np.flatnonzero(ok & (right | left) & (near < rho))
    if k.size == 0:
        return out
    # and that contact is nearer than k's beyond the gate too (its variance at its range on ray k's
    # bearing: the mirror is symmetric about its axis); a gap in the boundary is no nearer surface
    u = rel[k] / rho[k, None]
    var_near = radial_variance(
        camera,
        np.asarray(camera.mount, dtype=float) + u * near[k, None],
        pixel_sigma=pixel_sigma,
        radial_sigma_px=radial_sigma_px,
    )
    d = rho[k] - near[k]
    out[k] = d * d > gate * (var[k] + var_near)
    return out


def depth_jump(
    camera: HyperbolicMirror,
    track_m: np.ndarray,
    track_cov: np.ndarray,
    contact_m: np.ndarray,
    *,
    pixel_sigma: float,
    radial_sigma_px: float,
    gate: float,
) -> np.ndarray:
    """(K,) bool: the contact on a track's ray is another surface than the track's, by its depth.

    ``track_m`` (K, 2) [m] and ``track_cov`` (K, 2, 2) [m^2] are the tracks' filtered floor positions
    and their covariances, ``contact_m`` (K, 2) [m] the boundary contacts on their rays this frame
    (NaN: none, no jump). A jump is a difference of the floor ranges from the mirror axis beyond the
    chi-square (1 dof) ``gate`` on the radial variances of both (the contact's from the mirror
    Jacobian, :func:`radial_variance`). A person walking along the ray moves a few centimetres a
    frame, inside it; an occlusion junction sliding, or a floor-coloured base lost to the surface
    behind it, is a jump.
    """
    mount = np.asarray(camera.mount, dtype=float)
    ok = np.isfinite(contact_m[:, 0]) & np.isfinite(track_m[:, 0])
    out = np.zeros(ok.size, dtype=bool)
    if not ok.any():
        return out
    c, t = contact_m[ok] - mount, track_m[ok] - mount
    rho_c, rho_t = np.hypot(c[:, 0], c[:, 1]), np.hypot(t[:, 0], t[:, 1])
    u = c / np.maximum(rho_c, 1e-12)[:, None]
    var_t = np.einsum("ni,nij,nj->n", u, track_cov[ok], u)
    var_c = radial_variance(camera, contact_m[ok], pixel_sigma=pixel_sigma, radial_sigma_px=radial_sigma_px)
    d = rho_c - rho_t
    out[ok] = d * d > gate * (var_t + var_c)
    return out
