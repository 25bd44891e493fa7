"""Compiled twins of the probabilistic detector's noise models (``noise.py``): one loop over the tracks.

A frame computes, for a few hundred tracks, two 2x2 floor covariances each (the measurement's and
the static model's process noise); in numpy each is some tens of array calls on small arrays, so
numpy's per-call overhead, not the arithmetic, is the cost. The wrappers at the end take and return
what the numpy forms in ``noise.py`` do (see :mod:`probdet._jit`); the ``*_into`` loops write into
arrays the caller allocates. Conventions: pixels (u, v) [px], floor points (X, Y) in the robot
frame [m], ``J = d(u, v)/d(X, Y)`` [px/m] of eq. 10, gradient matrices (Gxx, Gxy, Gyy).
"""

from __future__ import annotations

import math

import numpy as np

from probdet._camera_compiled import mirror_jacobian_into
from probdet._jit import jit
from probdet.detectors.probabilistic.params import V_STATIC_VAR
from probdet.tracking import _MAX_INFLATION as MAX_INFLATION

__all__ = ["measurement_cov", "filter_noise", "finite_median"]


@jit
def _weak_direction(gxx, gxy, gyy):  # pragma: no cover - compiled
    """Eigenvalues (ascending) and the weak unit eigenvector of [[gxx, gxy], [gxy, gyy]] (eigh2's
    closed form)."""
    mean = 0.5 * (gxx + gyy)
    rad = math.hypot(0.5 * (gxx - gyy), gxy)
    phi = 0.5 * math.atan2(2.0 * gxy, gxx - gyy)
    return mean - rad, mean + rad, -math.sin(phi), math.cos(phi)


@jit
def measurement_cov_into(
    J, rel_uv, tensor, fb_px, scale, pixel_sigma, radial_sigma_px, aperture_power, out
):  # pragma: no cover - compiled
    """Floor covariances ``J^-1 S_px J^-T`` (N, 2, 2) [m^2] of tracked pixels.

    ``S_px = k^2 r r^T + C`` with ``r = rel_uv`` (N, 2) the pixel's offset from the image centre
    and ``k = radial_sigma_px / |r|`` (the radial term); ``C`` is Lucas-Kanade's aperture covariance
    from ``tensor`` (N, 3) when ``aperture_power > 0`` and ``tensor`` has N rows, else
    ``pixel_sigma^2 I``, times ``scale[i]^2`` when ``scale`` has N entries; a forward-backward error
    ``fb_px`` (N,) [px] (when it has N entries; NaN counts as 0) adds ``(fb / 1.488)^2 I``.
    """
    n = J.shape[0]
    use_tensor = aperture_power > 0.0 and tensor.shape[0] == n
    use_fb = fb_px.shape[0] == n
    use_scale = scale.shape[0] == n
    for i in range(n):
        ps2 = pixel_sigma * pixel_sigma * (scale[i] * scale[i] if use_scale else 1.0)
        a, b, c, d = J[i, 0, 0], J[i, 0, 1], J[i, 1, 0], J[i, 1, 1]
        inv_det = 1.0 / (a * d - b * c)
        i00, i01, i10, i11 = d * inv_det, -b * inv_det, -c * inv_det, a * inv_det
        ru, rv = rel_uv[i, 0], rel_uv[i, 1]
        k = radial_sigma_px / math.sqrt(max(ru * ru + rv * rv, 1e-24))
        s00, s01, s11 = k * ru * k * ru, k * ru * k * rv, k * rv * k * rv
        if use_tensor:
            lam0, lam1, wu, wv = _weak_direction(tensor[i, 0], tensor[i, 1], tensor[i, 2])
            floor = 1e-9 + 1e-6 * lam1
            lam0 = max(lam0, floor)
            lam1 = max(lam1, floor)
            grow = math.sqrt(max(min((lam1 / lam0) ** aperture_power, MAX_INFLATION) - 1.0, 0.0))
            wu *= grow
            wv *= grow
            s00 += ps2 * (wu * wu + 1.0)
            s01 += ps2 * (wu * wv)
            s11 += ps2 * (wv * wv + 1.0)
        else:
            s00 += ps2
            s11 += ps2
        if use_fb:
            e = fb_px[i] / 1.488
            if e == e:
                s00 += e * e
                s11 += e * e
        m00, m01 = i00 * s00 + i01 * s01, i00 * s01 + i01 * s11
        m10, m11 = i10 * s00 + i11 * s01, i10 * s01 + i11 * s11
        out[i, 0, 0] = m00 * i00 + m01 * i01
        out[i, 1, 1] = m10 * i10 + m11 * i11
        out[i, 0, 1] = out[i, 1, 0] = m00 * i10 + m01 * i11


@jit
def static_noise_into(
    J, du_px, tensor, scale, jitter_time_px2, motion_jitter, edge_slide, g_turn, S_odo, out
):  # pragma: no cover - compiled
    """Position process noise (N, 2, 2) [m^2] of a static point over one step.

    * ``s^2 (jitter_time_px2 + motion_jitter^2 |du|^2) J^-1 J^-T``: the tracker's drift and its error
      proportional to the predicted image motion ``du_px`` (N, 2) [px], ``s = scale[i]`` when
      ``scale`` has N entries, else 1;
    * ``a^2 (J^-1 w)(J^-1 w)^T`` with ``a = edge_slide * edginess * |w . du|``, ``w`` the weak
      direction of ``tensor`` (N, 3) (skipped when ``edge_slide`` is 0): sliding along an edge;
    * ``G S_odo G^T`` with ``G = [I | g_turn]`` (``g_turn`` (N, 2): d p / d dTheta of eq. 12,
      ``S_odo`` (3, 3) the step's odometry covariance; zeros for none).
    """
    use_scale = scale.shape[0] == J.shape[0]
    for i in range(J.shape[0]):
        a, b, c, d = J[i, 0, 0], J[i, 0, 1], J[i, 1, 0], J[i, 1, 1]
        inv_det = 1.0 / (a * d - b * c)
        i00, i01, i10, i11 = d * inv_det, -b * inv_det, -c * inv_det, a * inv_det
        du, dv = du_px[i, 0], du_px[i, 1]
        jit = jitter_time_px2 + motion_jitter * motion_jitter * (du * du + dv * dv)
        if use_scale:
            jit *= scale[i] * scale[i]
        q00 = jit * (i00 * i00 + i01 * i01)
        q11 = jit * (i10 * i10 + i11 * i11)
        q01 = jit * (i00 * i10 + i01 * i11)
        if edge_slide > 0.0:
            lam0, lam1, wu, wv = _weak_direction(tensor[i, 0], tensor[i, 1], tensor[i, 2])
            edginess = min(max(1.0 - lam0 / max(lam1, 1e-12), 0.0), 1.0)
            s = edge_slide * edginess * abs(wu * du + wv * dv)
            fx = (i00 * wu + i01 * wv) * s
            fy = (i10 * wu + i11 * wv) * s
            q00 += fx * fx
            q11 += fy * fy
            q01 += fx * fy
        gx, gy = g_turn[i, 0], g_turn[i, 1]
        # rows of G S are S[0] + gx S[2] and S[1] + gy S[2]; then (G S) G^T
        r00 = S_odo[0, 0] + gx * S_odo[2, 0]
        r01 = S_odo[0, 1] + gx * S_odo[2, 1]
        r02 = S_odo[0, 2] + gx * S_odo[2, 2]
        r11 = S_odo[1, 1] + gy * S_odo[2, 1]
        r12 = S_odo[1, 2] + gy * S_odo[2, 2]
        q00 += r00 + r02 * gx
        q11 += r11 + r12 * gy
        q01 += r01 + r02 * gy
        out[i, 0, 0] = q00
        out[i, 1, 1] = q11
        out[i, 0, 1] = out[i, 1, 0] = q01


@jit
def filter_inputs_into(
    x,
    mu,
    z,
    ok,
    tracked_uv,
    fb_px,
    scale,
    tensor,
    camera,
    motion,
    S_odo,
    pixel_sigma,
    aperture_power,
    jitter_time_px2,
    motion_jitter,
    edge_slide,
    q_accel,
    dt,
    v_static_var,
    R,
    Q,
):  # pragma: no cover - compiled
    """The noise of one frame of the probabilistic detector's two-model IMM, for L live tracks.

    ``x`` (L, 2, 4) and ``mu`` (L, 2) are the tracks' states (X, Y, vX, vY) [m, m/s] and model
    probabilities; ``z`` (L, 2) [m] their measurements (the tracked pixels ``tracked_uv`` (L, 2)
    [px] on the floor) where ``ok`` (L,); ``fb_px`` (L,) the forward-backward errors, ``scale``
    (L,) the tracking noise factor (the rim window), ``tensor`` (L, 3) the windows' gradient
    matrices. ``camera`` is (cx, cy, h, mount_x, mount_y, b, c, f), ``motion`` (3,) the odometry
    step (dX, dY, dTheta) of eq. 12 and ``S_odo`` (3, 3) its covariance.

    Writes the measurement covariances ``R`` (L, 2, 2) [m^2] (the identity where not ``ok``;
    :func:`measurement_cov_into`) and the process noise ``Q`` (L, 2, 4, 4): per
    model the shared velocity noise (``v_static_var`` I for the static model, white acceleration
    ``q_accel`` [m^2/s^3] over ``dt`` [s] for the moving one) plus, on the position, the static
    point's noise at its mixture position (:func:`static_noise_into`). The numpy form is
    ``noise._filter_noise_numpy`` (``measurement_covariance`` and ``process_noise``).
    """
    n = x.shape[0]
    cx, cy, h, mx, my, b, c, f = camera[0], camera[1], camera[2], camera[3], camera[4], camera[5], camera[6], camera[7]
    J = np.empty((n, 2, 2))
    rel = np.empty((n, 2))
    for i in range(n):
        rel[i, 0] = tracked_uv[i, 0] - cx
        rel[i, 1] = tracked_uv[i, 1] - cy
    mirror_jacobian_into(z, mx, my, b, c, f, h, J)
    measurement_cov_into(J, rel, tensor, fb_px, scale, pixel_sigma, 0.0, aperture_power, R)
    for i in range(n):
        if not ok[i]:
            R[i, 0, 0], R[i, 0, 1], R[i, 1, 0], R[i, 1, 1] = 1.0, 0.0, 0.0, 1.0
    co, si = math.cos(motion[2]), math.sin(motion[2])
    pos = np.empty((n, 2))
    du = np.empty((n, 2))
    g_turn = np.empty((n, 2))
    for i in range(n):
        px = mu[i, 0] * x[i, 0, 0] + mu[i, 1] * x[i, 1, 0]
        py = mu[i, 0] * x[i, 0, 1] + mu[i, 1] * x[i, 1, 1]
        pos[i, 0], pos[i, 1] = px, py
        du[i, 0] = (co * px - si * py + motion[0]) - px  # the static point's step [m], eq. 12
        du[i, 1] = (si * px + co * py + motion[1]) - py
        g_turn[i, 0] = -si * px - co * py  # d p' / d dTheta
        g_turn[i, 1] = co * px - si * py
    mirror_jacobian_into(pos, mx, my, b, c, f, h, J)
    for i in range(n):  # the step in the image [px]
        d0, d1 = du[i, 0], du[i, 1]
        du[i, 0] = J[i, 0, 0] * d0 + J[i, 0, 1] * d1
        du[i, 1] = J[i, 1, 0] * d0 + J[i, 1, 1] * d1
    noise = np.empty((n, 2, 2))
    static_noise_into(J, du, tensor, scale, jitter_time_px2, motion_jitter, edge_slide, g_turn, S_odo, noise)
    q3, q2, q1 = q_accel * dt**3 / 3.0, q_accel * dt**2 / 2.0, q_accel * dt
    for i in range(n):
        for m in range(2):
            for a in range(4):
                for k in range(4):
                    Q[i, m, a, k] = 0.0
            for a in range(2):
                for k in range(2):
                    Q[i, m, a, k] = noise[i, a, k]
            if m == 0:
                Q[i, 0, 2, 2] = v_static_var
                Q[i, 0, 3, 3] = v_static_var
            else:
                for a in range(2):
                    Q[i, 1, a, a] += q3
                    Q[i, 1, a, a + 2] = q2
                    Q[i, 1, a + 2, a] = q2
                    Q[i, 1, a + 2, a + 2] = q1


@jit
def finite_median(values):  # pragma: no cover - compiled
    """Median of the finite entries of ``values`` (N,) and their count (NaN median when there are none)."""
    keep = values[np.isfinite(values)]
    if keep.shape[0] == 0:
        return np.nan, 0
    return np.median(keep), keep.shape[0]


_EMPTY, _EMPTY_TENSOR = np.zeros(0), np.zeros((0, 3))  # "not given" to the kernels


def measurement_cov(
    camera, points, pixels, tensor, fb_error_px, scale, pixel_sigma, radial_sigma_px, aperture_power
) -> np.ndarray:
    """Floor covariances (N, 2, 2) [m^2]: ``noise._measurement_cov_numpy`` compiled."""
    out = np.empty((points.shape[0], 2, 2))
    rel = np.ascontiguousarray(pixels - (camera.cx, camera.cy))
    tensor = _EMPTY_TENSOR if tensor is None else np.ascontiguousarray(tensor)
    fb = _EMPTY if fb_error_px is None else np.ascontiguousarray(fb_error_px)
    scale = _EMPTY if scale is None else np.ascontiguousarray(scale)
    measurement_cov_into(
        camera.jacobian(points), rel, tensor, fb, scale, pixel_sigma, radial_sigma_px, aperture_power, out
    )
    return out


def filter_noise(
    camera, params, state, z, ok, tracked_uv, fb_error_px, rim, tensor, motion, S_odo, dt, pixel_sigma
) -> tuple[np.ndarray, np.ndarray]:
    """R (L, 2, 2) and Q (L, 2, 4, 4) of one IMM cycle: ``noise._filter_noise_numpy`` compiled (the
    mirror-Jacobian noise only)."""
    n = z.shape[0]
    R, Q = np.empty((n, 2, 2)), np.empty((n, 2, 4, 4))
    constants = np.array([camera.cx, camera.cy, camera.h, camera.mount_x, camera.mount_y, camera.b, camera.c, camera.f])
    scale = np.where(rim, params.rim_noise_scale, 1.0)
    proc = params.process
    filter_inputs_into(
        state.x,
        state.mu,
        z,
        ok,
        np.ascontiguousarray(tracked_uv),
        np.ascontiguousarray(fb_error_px),
        scale,
        tensor,
        constants,
        motion,
        S_odo,
        pixel_sigma,
        float(params.measurement.aperture_power),
        proc.static_jitter_px**2 * dt,
        float(proc.motion_jitter),
        float(proc.edge_slide),
        proc.accel_sigma**2,
        dt,
        V_STATIC_VAR,
        R,
        Q,
    )
    return R, Q
