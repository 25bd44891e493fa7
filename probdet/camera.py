"""The hyperbolic-mirror omnidirectional camera of paper Section 3.1.2 (eq. 10).

Mirror coordinates (FORMATS.md): origin midway between the two foci of the hyperboloid,
mirror focus at (0, 0, +c), camera pinhole at (0, 0, -c), Z up. The floor is the plane
``Z = camera.Z`` (negative). The robot frame has X forward, Y left; the mirror axis sits at
``mount`` in it. Pixels are ``u = cx + x`` (column) and ``v = cy + y`` (row), with (x, y)
from eq. 10 taken literally.

On the floor, eq. 10 depends on the mirror only through ``beta = b / c``, the focus height
``h = c - Z`` and ``f``. It is exactly the unified central catadioptric model (Geyer and
Daniilidis; Mei and Rives) with ``xi = 2 b c / (b^2 + c^2)`` and
``gamma = f (c^2 - b^2) / (b^2 + c^2)``; :meth:`HyperbolicMirror.unified` and
:meth:`HyperbolicMirror.from_unified` convert between the two.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from probdet._camera_numpy import _floor_point, _jacobian, _project_floor, _project_mirror
from probdet.errors import InputError, check_format, check_shape

#: a wide mirror's floor ends where rays look this little below the horizontal [rad] (0.5 degrees: floor points
#: 115 focus heights away, beyond any room's walls)
FLOOR_MIN_DEPRESSION_RAD = math.radians(0.5)

__all__ = ["HyperbolicMirror", "UnifiedCamera", "FORMAT", "FloorPoints"]

FORMAT = "probdet-camera/1"


@dataclass(frozen=True, slots=True)
class UnifiedCamera:
    """Unified (Mei / Geyer-Daniilidis) model of the same camera, for OpenCV omnidir, Kalibr, GTSAM.

    A point ``p = (x_c, y_c, z_c)`` in the unified camera frame is put on the unit sphere,
    ``s = p / |p|``, and imaged at ``u = cx + gamma s_x / (s_z + xi)``,
    ``v = cy + gamma s_y / (s_z + xi)`` (no skew, no distortion, ``fx = fy = gamma``).
    The unified frame's origin is the mirror focus; ``(x_c, y_c, z_c) = (X, Y, c - Z)`` for a
    point ``(X, Y, Z)`` in mirror coordinates, so z_c points down, toward the floor. That frame
    is left-handed, because the mirror reflects: a tool that insists on a right-handed frame sees
    the picture flipped, and its calibration absorbs that (FORMATS.md).
    """

    xi: float  # sphere shift [1]; 1 is a parabolic mirror, 0 a pinhole
    gamma: float  # generalised focal length [px]
    cx: float  # principal point column [px]
    cy: float  # principal point row [px]


@dataclass(frozen=True, slots=True)
class FloorPoints:
    """Result of :meth:`HyperbolicMirror.floor_point`.

    Attributes
    ----------
    points_robot_m : ndarray, shape (N, 2)
        Floor points (X, Y) in the robot frame [m]; NaN where ``valid`` is False.
    valid : ndarray of bool, shape (N,)
        True where the pixel lies inside the usable annulus and sees the floor.
    """

    points_robot_m: np.ndarray
    valid: np.ndarray


def _require(cond: bool, where: str, problem: str) -> None:
    if not cond:
        raise InputError(problem, where=f"field '{where}'")


@dataclass(frozen=True, slots=True)
class HyperbolicMirror:
    """Hyperbolic mirror and perspective camera of paper eq. 10, with its usable image annulus.

    The constants are validated on construction; an impossible camera raises
    :class:`~probdet.errors.InputError` naming the field.

    Examples
    --------
    >>> cam = HyperbolicMirror(b=0.0234, c=0.0365, f=320.0, Z=-1.0, cx=160.0, cy=120.0,
    ...                        r_min_px=20.0, r_max_px=115.0)
    >>> uv = cam.project(np.array([[2.0, 0.0]]))
    >>> bool(uv[0, 0] > 160.0 and abs(uv[0, 1] - 120.0) < 1e-12)   # forward is to the right
    True
    >>> np.allclose(cam.floor_point(uv).points_robot_m, [[2.0, 0.0]], atol=1e-9)
    True
    """

    b: float  # mirror constant b [m]
    c: float  # mirror constant c = sqrt(a^2 + b^2) [m]; focus at (0, 0, +c), pinhole at (0, 0, -c)
    f: float  # focal length [px]
    Z: float  # floor height in mirror coordinates [m], below the pinhole: Z < -c
    cx: float  # pixel column of the mirror axis [px]
    cy: float  # pixel row of the mirror axis [px]
    r_min_px: float  # inner radius of the usable annulus [px] (inside: the robot's own body)
    r_max_px: float  # outer radius of the usable annulus [px] (outside: the mirror rim)
    mount_x: float = 0.0  # mirror axis in the robot frame, X [m]
    mount_y: float = 0.0  # mirror axis in the robot frame, Y [m]
    pixel_sigma: float = 0.7  # 1-sigma noise of a tracked point [px]
    width: int | None = None  # image width [px], when known
    height: int | None = None  # image height [px], when known

    def __post_init__(self) -> None:
        for name in ("b", "c", "f", "Z", "cx", "cy", "r_min_px", "r_max_px", "mount_x", "mount_y", "pixel_sigma"):
            v = getattr(self, name)
            _require(
                isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v),
                name,
                f"must be a finite number, got {v!r}",
            )
        _require(self.b > 0.0, "b", f"mirror constant b must be > 0 m, got {self.b}")
        _require(self.c > self.b, "c", f"mirror constant c must be > b = {self.b} m, got {self.c}")
        _require(self.f > 0.0, "f", f"focal length must be > 0 px, got {self.f}")
        _require(
            self.Z < -self.c, "Z", f"floor height must be below the camera pinhole (Z < -c = {-self.c} m), got {self.Z}"
        )
        _require(self.r_min_px >= 0.0, "r_min_px", f"must be >= 0 px, got {self.r_min_px}")
        _require(
            self.r_max_px > self.r_min_px, "r_max_px", f"must be > r_min_px = {self.r_min_px}, got {self.r_max_px}"
        )
        _require(self.pixel_sigma > 0.0, "pixel_sigma", f"must be > 0 px, got {self.pixel_sigma}")
        for name in ("width", "height"):
            v = getattr(self, name)
            _require(
                v is None or (isinstance(v, int) and not isinstance(v, bool) and v > 0),
                name,
                f"must be a positive integer, got {v!r}",
            )
        if self.width is not None:
            _require(
                0.0 <= self.cx < self.width,
                "cx",
                f"mirror axis column {self.cx} is outside the image (width {self.width})",
            )
        if self.height is not None:
            _require(
                0.0 <= self.cy < self.height,
                "cy",
                f"mirror axis row {self.cy} is outside the image (height {self.height})",
            )
        if self.width is not None and self.height is not None:
            inner = min(self.cx, self.cy, self.width - self.cx, self.height - self.cy)
            _require(
                self.r_min_px < inner,
                "r_min_px",
                f"the annulus lies outside the {self.width}x{self.height} image "
                f"(r_min_px {self.r_min_px} >= {inner:.1f} px to the nearest edge)",
            )
        _require(self.unified().xi < 1.0, "b", "b/c gives a degenerate mirror")
        # the annulus must see the floor: its inner radius inside the floor's end (the rim, or for a wide mirror
        # rays 0.5 degrees below the horizontal, inside the horizon radius gamma / xi)
        _require(
            self.r_min_px < self.floor_r_max_px,
            "r_min_px",
            f"the annulus starts at {self.r_min_px} px, beyond where it sees the floor ({self.floor_r_max_px:.1f} px; "
            f"the horizon is at {self.horizon_px:.1f} px): it sees no floor",
        )

    # ---------------------------------------------------------------- derived constants
    @property
    def beta(self) -> float:
        """``b / c`` [1]: with ``h`` and ``f`` the only mirror quantities eq. 10 sees on the floor."""
        return self.b / self.c

    @property
    def h(self) -> float:
        """Height of the mirror focus above the floor, ``c - Z`` [m]."""
        return self.c - self.Z

    @property
    def mount(self) -> np.ndarray:
        """Mirror axis in the robot frame, shape (2,) [m]."""
        return np.array([self.mount_x, self.mount_y])

    def mount_world(self, pose_world: np.ndarray) -> np.ndarray:
        """The mirror axis (where the focus stands above the floor) in the world frame, shape (2,) [m], for the
        robot at ``pose_world`` (3,) (x [m], y [m], heading [rad])."""
        pose = np.asarray(pose_world, dtype=float)
        c, s = math.cos(pose[2]), math.sin(pose[2])
        return pose[:2] + np.array([c * self.mount_x - s * self.mount_y, s * self.mount_x + c * self.mount_y])

    def unified(self) -> UnifiedCamera:
        """The equivalent unified camera (xi, gamma, cx, cy); exact for every point, floor or not."""
        s = self.b * self.b + self.c * self.c
        return UnifiedCamera(
            xi=2.0 * self.b * self.c / s, gamma=self.f * (self.c * self.c - self.b * self.b) / s, cx=self.cx, cy=self.cy
        )

    @classmethod
    def from_unified(
        cls, unified: UnifiedCamera, *, c: float, Z: float, r_min_px: float, r_max_px: float, **kwargs: Any
    ) -> HyperbolicMirror:
        """Camera whose eq. 10 equals ``unified``, with ``c`` (data sheet) and floor height ``Z`` given.

        ``xi = 2 beta / (1 + beta^2)`` is inverted as ``beta = (1 - sqrt(1 - xi^2)) / xi``, and
        ``f = gamma (1 + beta^2) / (1 - beta^2)``. Requires ``0 < xi < 1`` (a hyperbolic mirror).
        """
        xi = float(unified.xi)
        if not 0.0 < xi < 1.0:
            raise InputError(f"a hyperbolic mirror needs 0 < xi < 1, got xi={xi}", where="field 'xi'")
        beta = (1.0 - math.sqrt(1.0 - xi * xi)) / xi
        f = unified.gamma * (1.0 + beta * beta) / (1.0 - beta * beta)
        return cls(
            b=beta * c, c=c, f=f, Z=Z, cx=unified.cx, cy=unified.cy, r_min_px=r_min_px, r_max_px=r_max_px, **kwargs
        )

    def with_params(self, **changes: Any) -> HyperbolicMirror:
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    # ---------------------------------------------------------------- eq. 10
    def _to_mirror(self, points: np.ndarray) -> np.ndarray:
        """(N, 2) robot-frame floor points or (N, 3) points -> (N, 3) mirror coordinates [m]."""
        p = np.asarray(points, dtype=float)
        if p.ndim != 2 or p.shape[1] not in (2, 3):
            raise InputError(f"points must have shape (N, 2) or (N, 3), got {p.shape}")
        out = np.empty((p.shape[0], 3))
        out[:, 0] = p[:, 0] - self.mount_x
        out[:, 1] = p[:, 1] - self.mount_y
        out[:, 2] = self.Z if p.shape[1] == 2 else p[:, 2]
        return out

    def project(self, points: np.ndarray) -> np.ndarray:
        """Pixels of points by paper eq. 10.

        Parameters
        ----------
        points : ndarray, shape (N, 2) or (N, 3)
            (N, 2): floor points (X, Y) in the robot frame [m], at height ``Z``.
            (N, 3): (X, Y) in the robot frame and Z the height in mirror coordinates [m].

        Returns
        -------
        ndarray, shape (N, 2)
            Pixels (u, v) [px]; NaN where the point is not imaged by the mirror (the
            denominator of eq. 10 is not negative: beyond the hyperboloid's asymptote).

        References
        ----------
        Paper eq. 10.
        """
        if np.ndim(points) == 2 and np.shape(points)[1] == 2:  # floor points: one kernel
            return _project_floor(self, np.asarray(points, dtype=float))
        p = self._to_mirror(points)
        return _project_mirror(p, self.b, self.c, self.f, self.cx, self.cy)

    @property
    def horizon_px(self) -> float:
        """Image radius [px] where the reflected rays are horizontal (``gamma / xi``): inside it the mirror sees
        the floor, beyond it walls and ceiling."""
        uc = self.unified()
        return float(uc.gamma / uc.xi)

    @property
    def floor_r_max_px(self) -> float:
        """Outer radius [px] of the part of the usable annulus that images the floor.

        ``r_max_px`` when the rim lies inside the horizon (the floor is seen to the rim); for a wide mirror whose
        rim lies at or beyond the horizon, the radius of rays :data:`FLOOR_MIN_DEPRESSION_RAD` below the
        horizontal (floor points about 115 focus heights away): the annulus beyond images walls and ceiling.
        """
        if self.r_max_px < self.horizon_px:
            return float(self.r_max_px)
        h = self.h
        return float(self.radius_px(np.array(h / math.tan(FLOOR_MIN_DEPRESSION_RAD))))

    def radius_px(self, range_m: np.ndarray) -> np.ndarray:
        """Image radius [px] of floor points at distance ``range_m`` [m] from the mirror axis (any shape)."""
        R = np.asarray(range_m, dtype=float)
        b, c, h = self.b, self.c, self.h
        return self.f * (c * c - b * b) * R / ((b * b + c * c) * h + 2.0 * b * c * np.hypot(R, h))

    def range_m(self, radius_px: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`radius_px`: floor distance [m] from image radius [px] (any shape).

        NaN where the ray misses the floor (at or beyond the horizon radius ``gamma / xi``).
        Closed form through the unified model's back-projection onto the unit sphere.
        """
        uc = self.unified()
        m = np.asarray(radius_px, dtype=float) / uc.gamma
        lam = (uc.xi + np.sqrt(1.0 + (1.0 - uc.xi * uc.xi) * m * m)) / (1.0 + m * m)
        s_r = lam * m  # radial component of the unit ray
        s_down = lam - uc.xi  # downward component
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(s_down > 0.0, self.h * s_r / s_down, np.nan)

    def floor_point(self, pixels_uv: np.ndarray, *, strict: bool = False) -> FloorPoints:
        """Exact inverse of eq. 10 for floor points.

        Parameters
        ----------
        pixels_uv : ndarray, shape (N, 2)
            Pixels (u, v) [px].
        strict : bool
            Raise :class:`~probdet.errors.InputError` instead of returning NaN when any pixel
            lies outside the usable annulus.

        Returns
        -------
        FloorPoints
            ``points_robot_m`` (N, 2) [m] in the robot frame, NaN where ``valid`` (N,) is False:
            outside ``[r_min_px, r_max_px]``, non-finite, or not seeing the floor.
        """
        uv = np.asarray(pixels_uv, dtype=float)
        check_shape(uv, "(N, 2)", name="pixels_uv")
        pts, valid = _floor_point(self, uv)
        if strict and not np.all(valid):
            self._refuse_outside(uv, valid)
        return FloorPoints(points_robot_m=pts, valid=valid)

    def _refuse_outside(self, uv: np.ndarray, valid: np.ndarray) -> None:
        """Raise InputError naming the first pixel (N, 2) of ``uv`` that is not ``valid`` (N,)."""
        i = int(np.flatnonzero(~valid)[0])
        raise InputError(
            f"pixel {i} at ({uv[i, 0]:.2f}, {uv[i, 1]:.2f}) is outside the usable "
            f"annulus [{self.r_min_px}, {self.r_max_px}] px"
        )

    def jacobian(self, points_robot_m: np.ndarray) -> np.ndarray:
        """Analytic d(u, v)/d(X, Y) of eq. 10 on the floor.

        With ``D = sqrt(X^2 + Y^2 + h^2)``, ``den = (b^2 + c^2) h + 2 b c D`` and
        ``g = f (c^2 - b^2) / den``, ``J = g (I - 2 b c / (D den) p p^T)`` for ``p = (X, Y)``
        relative to the mirror axis.

        Parameters
        ----------
        points_robot_m : ndarray, shape (N, 2)
            Floor points in the robot frame [m].

        Returns
        -------
        ndarray, shape (N, 2, 2)
            ``J[n, i, j] = d pixel_i / d X_j`` [px/m], rows (u, v), columns (X, Y).
        """
        p = np.asarray(points_robot_m, dtype=float)
        check_shape(p, "(N, 2)", name="points_robot_m")
        return _jacobian(self, p)

    def metres_per_pixel(self, range_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Floor resolution at distance ``range_m`` [m] from the mirror axis (any shape).

        Returns
        -------
        radial, tangential : ndarray
            Metres on the floor per image pixel along the ray (``1 / (dr/dR)``) and across it
            (``R / r``), same shape as ``range_m`` [m/px]. This is paper Section 4.3.2's
            "a few pixels become a few metres", quantified.
        """
        R = np.asarray(range_m, dtype=float)
        b, c, h = self.b, self.c, self.h
        D = np.hypot(R, h)
        den = (b * b + c * c) * h + 2.0 * b * c * D
        g = self.f * (c * c - b * b) / den
        dr_dR = g * (1.0 - 2.0 * b * c * R * R / (D * den))
        return 1.0 / dr_dR, 1.0 / g  # tangential: R / r = 1 / g

    def floor_ring_m(self) -> tuple[float, float]:
        """Floor distances [m] from the mirror axis seen by the usable annulus: (inner, outer)."""
        lo, hi = self.range_m(np.array([self.r_min_px, self.floor_r_max_px]))
        return float(lo), float(hi) if np.isfinite(hi) else math.inf

    # ---------------------------------------------------------------- mappings
    def to_mapping(self) -> dict[str, Any]:
        """The camera file of FORMATS.md as a plain mapping (``format: probdet-camera/1``)."""
        d = asdict(self)
        out: dict[str, Any] = {"format": FORMAT, "model": "hyperbolic"}
        for k in ("b", "c", "f", "Z", "cx", "cy", "r_min_px", "r_max_px"):
            out[k] = float(d[k])
        out["mount"] = {"x": float(self.mount_x), "y": float(self.mount_y)}
        out["pixel_sigma"] = float(self.pixel_sigma)
        if self.width is not None:
            out["width"] = self.width
        if self.height is not None:
            out["height"] = self.height
        return out

    @classmethod
    def from_mapping(cls, data: Any, *, require_format: bool = True) -> HyperbolicMirror:
        """Camera from the mapping of a camera file; :class:`InputError` names the bad field.

        ``require_format=False`` accepts an inline mapping without a ``format`` key.
        """
        if not isinstance(data, dict):
            raise InputError(f"a camera must be a mapping, got {type(data).__name__}")
        fmt = data.get("format")
        if fmt is None and require_format:
            raise InputError(f"missing 'format: {FORMAT}'", where="field 'format'")
        if fmt is not None:
            check_format(fmt, FORMAT)
        model = data.get("model", "hyperbolic")
        if model != "hyperbolic":
            raise InputError(
                f"unknown camera model {model!r}; the only model in v1 is 'hyperbolic'", where="field 'model'"
            )
        required = ("b", "c", "f", "Z", "cx", "cy", "r_min_px", "r_max_px")
        known = {"format", "model", "mount", "pixel_sigma", "width", "height", *required}
        for k in data:
            if k not in known:
                raise InputError(f"unknown field; known fields are {sorted(known)}", where=f"field '{k}'")
        kwargs: dict[str, Any] = {}
        for k in required:
            if k not in data:
                raise InputError("missing required field", where=f"field '{k}'")
            kwargs[k] = _number(data[k], k)
        if "pixel_sigma" in data:
            kwargs["pixel_sigma"] = _number(data["pixel_sigma"], "pixel_sigma")
        mount = data.get("mount") or {}
        if not isinstance(mount, dict) or set(mount) - {"x", "y"}:
            raise InputError("must be a mapping {x: metres, y: metres}", where="field 'mount'")
        kwargs["mount_x"] = _number(mount.get("x", 0.0), "mount.x")
        kwargs["mount_y"] = _number(mount.get("y", 0.0), "mount.y")
        for k in ("width", "height"):
            if k in data:
                v = data[k]
                if isinstance(v, bool) or not isinstance(v, int):
                    raise InputError(f"must be a positive integer, got {v!r}", where=f"field '{k}'")
                kwargs[k] = v
        return cls(**kwargs)


def _number(v: Any, name: str) -> float:
    try:
        ok = not isinstance(v, bool) and isinstance(v, int | float) and math.isfinite(float(v))
    except OverflowError:  # an integer too large for a float
        ok = False
    if not ok:
        raise InputError(f"must be a finite number, got {str(v)[:40]}", where=f"field '{name}'")
    return float(v)
