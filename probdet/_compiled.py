"""Per-point and per-pixel kernels of the detectors compiled with Numba: one loop over the points.

A detector frame computes, for a few hundred tracked points, each tracking window's gradient
matrix and two 2x2 floor covariances (the measurement's and the static model's process noise),
plus a few per-ray and per-pixel reductions. In numpy each of those is some tens of array calls on
arrays of a few hundred elements, so numpy's per-call overhead, not the arithmetic, is the cost.
Here every point's few dozen operations run in one compiled loop. The formulas are those of the
numpy forms named in each docstring, which stay as the reference (the tests hold the kernels to
them) and as the fallback when Numba cannot be imported (:data:`AVAILABLE`).

Conventions: pixels (u, v) [px], floor points (X, Y) in the robot frame [m], ``J = d(u, v)/d(X, Y)``
[px/m] of eq. 10, gradient matrices as (Gxx, Gxy, Gyy) [grey levels^2 / px^2]. Inputs are
C-contiguous float64 (uint8 for images, intp for indices) and outputs are written into arrays the
caller allocates. Compiled code is cached on disk, so a new process does not compile again.
"""

from __future__ import annotations

import math

import numpy as np

try:
    import numba
except ImportError:  # pragma: no cover - numba is a dependency; this keeps numpy as the fallback
    numba = None

__all__ = ["AVAILABLE", "window_tensor_into", "measurement_cov_into", "static_noise_into", "median_gain",
           "nearest_beside_into", "nearest_donor_into", "as_pixels", "finite_median", "project_floor_into",
           "floor_point_into", "mirror_jacobian_into", "filter_inputs_into", "beside_nearer_into"]

AVAILABLE = numba is not None
MAX_INFLATION = 1e6  # largest variance inflation of the weak direction (tracking.lk_covariance)


def _jit(fn):
    return numba.njit(cache=True, nogil=True)(fn) if AVAILABLE else fn


@_jit
def _weak_direction(gxx, gxy, gyy):  # pragma: no cover - compiled
    """Eigenvalues (ascending) and the weak unit eigenvector of [[gxx, gxy], [gxy, gyy]] (eigh2's
    closed form)."""
    mean = 0.5 * (gxx + gyy)
    rad = math.hypot(0.5 * (gxx - gyy), gxy)
    phi = 0.5 * math.atan2(2.0 * gxy, gxx - gyy)
    return mean - rad, mean + rad, -math.sin(phi), math.cos(phi)


@_jit
def window_tensor_into(gray, u, v, windows, out):  # pragma: no cover - compiled
    """Gradient matrices (N, 3) of windows of side ``windows`` (N,) centred at integer pixels ``u``, ``v`` (N,).

    Central differences with the image's edges replicated, summed over the window; ``gray`` (H, W)
    uint8. The numpy form is :func:`probdet.tracking.window_tensor`.
    """
    h, w = gray.shape
    for k in range(u.shape[0]):
        window = windows[k]
        half = window // 2
        sxx = 0.0
        sxy = 0.0
        syy = 0.0
        u0, v0 = u[k] - half, v[k] - half  # the window's first column and row
        if u0 >= 1 and v0 >= 1 and u0 + window < w and v0 + window < h:  # inside: no clamping
            ixx = 0  # exact integer sums (at most 225 * 255^2 per window at the default size)
            ixy = 0
            iyy = 0
            for y in range(v0, v0 + window):
                for x in range(u0, u0 + window):
                    ix = np.int64(gray[y, x + 1]) - np.int64(gray[y, x - 1])
                    iy = np.int64(gray[y + 1, x]) - np.int64(gray[y - 1, x])
                    ixx += ix * ix
                    ixy += ix * iy
                    iyy += iy * iy
            sxx, sxy, syy = float(ixx), float(ixy), float(iyy)
            out[k, 0] = 0.25 * sxx
            out[k, 1] = 0.25 * sxy
            out[k, 2] = 0.25 * syy
            continue
        for dy in range(-half, window - half):
            y0 = v[k] + dy  # every coordinate clamped on its own: the replicated border
            y, ym, yp = min(max(y0, 0), h - 1), min(max(y0 - 1, 0), h - 1), min(max(y0 + 1, 0), h - 1)
            for dx in range(-half, window - half):
                x0 = u[k] + dx
                x, xm, xp = min(max(x0, 0), w - 1), min(max(x0 - 1, 0), w - 1), min(max(x0 + 1, 0), w - 1)
                ix = float(gray[y, xp]) - float(gray[y, xm])
                iy = float(gray[yp, x]) - float(gray[ym, x])
                sxx += ix * ix
                sxy += ix * iy
                syy += iy * iy
        out[k, 0] = 0.25 * sxx
        out[k, 1] = 0.25 * sxy
        out[k, 2] = 0.25 * syy


@_jit
def measurement_cov_into(J, rel_uv, tensor, fb_px, scale, pixel_sigma, radial_sigma_px, aperture_power,
                         out):  # pragma: no cover - compiled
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


@_jit
def static_noise_into(J, du_px, tensor, scale, jitter_time_px2, motion_jitter, edge_slide, g_turn, S_odo,
                      out):  # pragma: no cover - compiled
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


@_jit
def median_gain(prev, cur, sample, min_level, min_count):  # pragma: no cover - compiled
    """Median of ``cur / prev`` over the flat pixel indices ``sample`` (K,) where ``prev >= min_level``
    (images uint8, any shape); NaN when fewer than ``min_count`` pixels qualify."""
    a = prev.ravel()
    b = cur.ravel()
    ratio = np.empty(sample.shape[0])
    k = 0
    for i in range(sample.shape[0]):
        g0 = float(a[sample[i]])
        if g0 >= min_level:
            ratio[k] = float(b[sample[i]]) / g0
            k += 1
    if k < min_count:
        return np.nan
    return np.median(ratio[:k])


@_jit
def finite_median(values):  # pragma: no cover - compiled
    """Median of the finite entries of ``values`` (N,) and their count (NaN median when there are none)."""
    keep = values[np.isfinite(values)]
    if keep.shape[0] == 0:
        return np.nan, 0
    return np.median(keep), keep.shape[0]


@_jit
def nearest_beside_into(r, half, out):  # pragma: no cover - compiled
    """``out[k] = min(r[k - half[k] .. k - 1], r[k + 1 .. k + half[k]])`` (n,), indices circular.

    The numpy form is :func:`probdet.detectors.frontend.circular_range_min` over the two runs.
    """
    n = r.shape[0]
    for k in range(n):
        best = np.inf
        for j in range(1, half[k] + 1):
            best = min(best, r[(k + j) % n], r[(k - j) % n])
        out[k] = best


@_jit
def nearest_donor_into(z, Rz, x, P, mu, donors, j_out, d2_out):  # pragma: no cover - compiled
    """For each point ``z`` (n, 2) with covariance ``Rz`` (n, 2, 2), the donor track of least
    ``(z - d)^T (Rz + C_d)^-1 (z - d)``, ``d`` and ``C_d`` the model-probability-weighted position
    and position covariance of track ``donors[k]`` (D,) of the two-model states ``x`` (S, 2, 4),
    ``P`` (S, 2, 4, 4), ``mu`` (S, 2): its position k in ``donors`` in ``j_out`` (n,) and that
    distance in ``d2_out`` (n,) (-1 and inf when there is no donor or every sum is singular)."""
    D = donors.shape[0]
    dpos = np.empty((D, 2))
    dcov = np.empty((D, 3))
    for k in range(D):
        s = donors[k]
        w0, w1 = mu[s, 0], mu[s, 1]
        dpos[k, 0] = w0 * x[s, 0, 0] + w1 * x[s, 1, 0]
        dpos[k, 1] = w0 * x[s, 0, 1] + w1 * x[s, 1, 1]
        dcov[k, 0] = w0 * P[s, 0, 0, 0] + w1 * P[s, 1, 0, 0]
        dcov[k, 1] = w0 * P[s, 0, 0, 1] + w1 * P[s, 1, 0, 1]
        dcov[k, 2] = w0 * P[s, 0, 1, 1] + w1 * P[s, 1, 1, 1]
    for i in range(z.shape[0]):
        best = np.inf
        arg = -1
        for j in range(D):
            a = z[i, 0] - dpos[j, 0]
            b = z[i, 1] - dpos[j, 1]
            s00 = Rz[i, 0, 0] + dcov[j, 0]
            s01 = Rz[i, 0, 1] + dcov[j, 1]
            s11 = Rz[i, 1, 1] + dcov[j, 2]
            det = s00 * s11 - s01 * s01
            if det > 0.0:
                d2 = (s11 * a * a - 2.0 * s01 * a * b + s00 * b * b) / det
                if d2 < best:
                    best = d2
                    arg = j
        j_out[i] = arg
        d2_out[i] = best


@_jit
def beside_nearer_into(boundary_uv, found, cx, cy, r_max_px, window_px, jump_px, out):  # pragma: no cover
    """Rays (R,) whose boundary ``boundary_uv`` (R, 2) [px] lies more than ``jump_px`` farther from the
    image centre (``cx``, ``cy``) than a boundary within the tracking window's angular half-width
    (``window_px`` / 2 at the boundary's radius, at least one ray); rays not ``found`` count as free to
    ``r_max_px``. The numpy form is :meth:`probdet.detectors.frontend.FrontEnd.beside_nearer`."""
    n = boundary_uv.shape[0]
    r = np.empty(n)
    half = np.empty(n, dtype=np.intp)
    for k in range(n):
        r[k] = math.hypot(boundary_uv[k, 0] - cx, boundary_uv[k, 1] - cy) if found[k] else r_max_px
        h = math.ceil(math.degrees((window_px / 2.0) / max(r[k], 1.0)) * n / 360.0)
        half[k] = min(max(h, 1), n - 1)
    near = np.empty(n)
    nearest_beside_into(r, half, near)
    for k in range(n):
        out[k] = found[k] and r[k] - near[k] > jump_px


@_jit
def project_floor_into(points, mount_x, mount_y, Z, b, c, f, cx, cy, out):  # pragma: no cover - compiled
    """Pixels (N, 2) of floor points (N, 2) [m] by eq. 10; NaN where the denominator is not negative.

    The numpy form is :meth:`probdet.camera.HyperbolicMirror.project`.
    """
    k = b * b + c * c
    num = f * (b * b - c * c)
    dz = Z - c
    for i in range(points.shape[0]):
        X = points[i, 0] - mount_x
        Y = points[i, 1] - mount_y
        den = k * dz - 2.0 * b * c * math.sqrt(X * X + Y * Y + dz * dz)
        if den < 0.0:
            scale = num / den
            out[i, 0] = cx + X * scale
            out[i, 1] = cy + Y * scale
        else:
            out[i, 0] = np.nan
            out[i, 1] = np.nan


@_jit
def floor_point_into(uv, cx, cy, gamma, xi, h, mount_x, mount_y, r_min_px, r_max_px, out,
                     valid):  # pragma: no cover - compiled
    """Floor points (N, 2) [m] of pixels (N, 2) (the exact inverse of eq. 10 through the unified
    model ``gamma``, ``xi``) and ``valid`` (N,): inside ``[r_min_px, r_max_px]`` and seeing the floor
    (NaN points elsewhere). The numpy form is :meth:`probdet.camera.HyperbolicMirror.floor_point`.
    """
    inv_g2 = 1.0 / (gamma * gamma)
    rmin2, rmax2 = r_min_px * r_min_px, r_max_px * r_max_px
    for i in range(uv.shape[0]):
        x = uv[i, 0] - cx
        y = uv[i, 1] - cy
        r2 = x * x + y * y
        m2 = r2 * inv_g2
        lam = (xi + math.sqrt(1.0 + (1.0 - xi * xi) * m2)) / (1.0 + m2)
        s_down = lam - xi
        ok = r2 >= rmin2 and r2 <= rmax2 and s_down > 0.0
        valid[i] = ok
        if ok:
            k = (h / gamma) * lam / s_down
            out[i, 0] = x * k + mount_x
            out[i, 1] = y * k + mount_y
        else:
            out[i, 0] = np.nan
            out[i, 1] = np.nan


@_jit
def mirror_jacobian_into(points, mount_x, mount_y, b, c, f, h, out):  # pragma: no cover - compiled
    """``J = d(u, v)/d(X, Y)`` (N, 2, 2) [px/m] of eq. 10 at floor points (N, 2) [m].

    The numpy form is :meth:`probdet.camera.HyperbolicMirror.jacobian`.
    """
    k = b * b + c * c
    num = f * (c * c - b * b)
    for i in range(points.shape[0]):
        qx = points[i, 0] - mount_x
        qy = points[i, 1] - mount_y
        D = math.sqrt(qx * qx + qy * qy + h * h)
        den = k * h + 2.0 * b * c * D
        g = num / den
        gk = g * (2.0 * b * c) / (D * den)
        out[i, 0, 0] = g - gk * qx * qx
        out[i, 1, 1] = g - gk * qy * qy
        out[i, 0, 1] = -gk * qx * qy
        out[i, 1, 0] = out[i, 0, 1]


@_jit
def filter_inputs_into(x, mu, z, ok, tracked_uv, fb_px, scale, tensor, camera, motion, S_odo, pixel_sigma,
                       aperture_power, jitter_time_px2, motion_jitter, edge_slide, q_accel, dt, v_static_var,
                       R, Q):  # pragma: no cover - compiled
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
    point's noise at its mixture position (:func:`static_noise_into`). The numpy form is the
    numpy path of ``ProbabilisticDetector._filter`` (its ``_meas_cov`` and ``_models``).
    """
    n = x.shape[0]
    cx, cy, h, mx, my, b, c, f = camera[0], camera[1], camera[2], camera[3], camera[4], camera[5], camera[6], \
        camera[7]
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
    q3, q2, q1 = q_accel * dt ** 3 / 3.0, q_accel * dt ** 2 / 2.0, q_accel * dt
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


@_jit
def _as_pixels_into(uv, h, w, u, v):  # pragma: no cover - compiled
    for i in range(uv.shape[0]):
        x, y = uv[i, 0], uv[i, 1]
        u[i] = int(min(max(np.rint(x if x == x else 0.0), 0.0), w - 1.0))
        v[i] = int(min(max(np.rint(y if y == y else 0.0), 0.0), h - 1.0))


def as_pixels(pixels_uv: np.ndarray, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Rounded (half to even), clamped integer window centres (u, v), each (N,) intp, of pixels (N, 2)
    in an image of ``shape`` (H, W) (NaN rows give the window at (0, 0))."""
    h, w = shape
    if AVAILABLE:
        u, v = np.empty(pixels_uv.shape[0], dtype=np.intp), np.empty(pixels_uv.shape[0], dtype=np.intp)
        _as_pixels_into(np.ascontiguousarray(pixels_uv, dtype=np.float64), h, w, u, v)
        return u, v
    u = np.clip(np.rint(np.nan_to_num(pixels_uv[:, 0])), 0, w - 1).astype(np.intp)
    v = np.clip(np.rint(np.nan_to_num(pixels_uv[:, 1])), 0, h - 1).astype(np.intp)
    return u, v
