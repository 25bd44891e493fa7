"""Tests of probdet.calibration (paper eq. 11 and the GTSAM fit) and ``probdet calibrate``."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from probdet import calibration as calib
from probdet.calibration import FloorParameters, calibrate, floor_grid_points
from probdet.calibration import floor_model as cmodel
from probdet.camera import HyperbolicMirror
from probdet.cli import main
from probdet.errors import InputError
from probdet.io.camera_file import load_camera
from probdet.io.tables import Column, read_csv_table

REPO = Path(__file__).resolve().parents[1]
DEFAULT = REPO / "models" / "cameras" / "default.yaml"
SAMPLE = REPO / "models" / "calibration" / "sample_points.csv"
NOISE_PX = 0.5


@pytest.fixture(scope="module")
def initial() -> HyperbolicMirror:
    return load_camera(DEFAULT)


def _true_camera(initial: HyperbolicMirror, beta: float | None = None) -> HyperbolicMirror:
    """The camera the data come from: the data-sheet mirror mounted 4 cm higher, other lens."""
    return FloorParameters(beta=initial.beta if beta is None else beta, h=1.08, f=315.0, cx=161.2, cy=118.7).camera(
        initial
    )


def _data(camera: HyperbolicMirror, rng: np.random.Generator, n: int) -> tuple[np.ndarray, ...]:
    grid = floor_grid_points(camera)
    pts = grid[rng.choice(len(grid), n, replace=False)]
    noise = rng.normal(0.0, NOISE_PX, (n, 2))
    return pts, camera.project(pts) + noise, noise


# ------------------------------------------------------------------ the model
def test_floor_model_is_eq10_and_its_jacobian_is_right() -> None:
    rng = np.random.default_rng(41)
    cam = HyperbolicMirror(
        b=0.03, c=0.042, f=350.0, Z=-0.9, cx=170.0, cy=130.0, r_min_px=10.0, r_max_px=140.0, mount_x=0.05, mount_y=-0.1
    )
    pts = rng.uniform(-4, 4, (60, 2))
    theta = FloorParameters.of_camera(cam).to_array()
    q = pts - cam.mount
    assert_allclose(calib.project_floor(theta, q), cam.project(pts), rtol=0, atol=1e-10)
    # eq. 10 on the floor sees (b, c, Z) only through beta = b/c and h = c - Z
    same = cam.with_params(b=2 * cam.b, c=2 * cam.c, Z=2 * cam.c - cam.h)  # same beta and h
    assert_allclose(same.project(pts), cam.project(pts), rtol=0, atol=1e-9)
    # analytic Jacobians, in (beta, h, f, cx, cy) and in the unified coordinates
    _, J = cmodel._model(theta, q, True)
    phi = cmodel._to_unified(theta)
    uv_phi, J_phi = cmodel._model_unified(phi, q)
    assert_allclose(uv_phi, cam.project(pts), rtol=0, atol=1e-10)
    for x, model, Jx in (
        (theta, lambda t: cmodel._model(t, q, False)[0], J),
        (phi, lambda p: cmodel._model_unified(p, q)[0], J_phi),
    ):
        for k in range(5):
            eps = 1e-6 * max(1.0, abs(x[k]))
            d = np.zeros(5)
            d[k] = eps
            fd = (model(x + d) - model(x - d)) / (2 * eps)
            assert_allclose(Jx[:, :, k], fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())
    # the coordinate change and its derivative
    assert_allclose(cmodel._from_unified(phi), theta, rtol=1e-13)
    T = cmodel._d_unified(theta)
    for k in range(5):
        d = np.zeros(5)
        d[k] = 1e-7 * max(1.0, abs(theta[k]))
        assert_allclose(
            T[:, k], (cmodel._to_unified(theta + d) - cmodel._to_unified(theta - d)) / (2 * d[k]), rtol=1e-6, atol=1e-9
        )


def test_beta_is_barely_determined_by_floor_points(initial: HyperbolicMirror) -> None:
    """docs/camera.md's identifiability claim: a very different mirror fits the same floor pixels.

    With beta 0.55 instead of 0.64 (b 14% off), fitting only h, f, cx, cy to the noise-free pixels
    of the whole grid leaves 0.03 px RMS, a twentieth of the pixel noise, with f 86 px off.
    """
    true = _true_camera(initial)
    pts = floor_grid_points(true)
    uv = true.project(pts)
    wrong_start = true.with_params(b=0.55 * true.c)
    fit = calibrate(pts, uv, wrong_start, method="gtsam", fixed=("beta",))
    assert fit.rms_px < 0.05
    assert abs(fit.params.f - true.f) > 60.0
    # while with beta right, the same fit is exact
    exact = calibrate(pts, uv, true.with_params(f=300.0, Z=true.Z - 0.05), fixed=("beta",))
    assert exact.rms_px < 1e-6
    assert_allclose(exact.params.to_array(), FloorParameters.of_camera(true).to_array(), rtol=1e-8)


# ------------------------------------------------------------------ recovery
MODES = [
    pytest.param("nelder-mead", {}, id="nelder-mead-five"),
    pytest.param("nelder-mead", {"fixed": ("beta",)}, id="nelder-mead-fix-beta"),
    pytest.param("gtsam", {"beta_sigma": 0.01}, id="gtsam-five-beta-prior"),
    pytest.param("gtsam", {"fixed": ("beta",)}, id="gtsam-fix-beta"),
]


@pytest.mark.parametrize("method, options", MODES)
@pytest.mark.parametrize("n", [30, 60, 100])
def test_recovers_the_camera(initial: HyperbolicMirror, method: str, options: dict, n: int) -> None:
    rng = np.random.default_rng(1000 + n)
    # a true beta off the data sheet (within the prior) unless the fit holds beta there
    beta = initial.beta if "fixed" in options else initial.beta + 0.008
    true = _true_camera(initial, beta)
    pts, uv, noise = _data(true, rng, n)
    res = calibrate(pts, uv, initial, method=method, **options)
    noise_rms = float(np.sqrt(np.mean(noise**2)))
    # the fit explains the data down to the noise (the noise actually drawn, within 10%) ...
    assert abs(res.rms_px - noise_rms) < 0.1 * noise_rms
    assert res.rms_px < 1.1 * NOISE_PX
    # ... and maps the whole floor ring like the true camera, far better than the start does
    grid = floor_grid_points(true, 0.1)
    err = np.sqrt(np.mean((res.camera.project(grid) - true.project(grid)) ** 2))
    err0 = np.sqrt(np.mean((initial.project(grid) - true.project(grid)) ** 2))
    assert err < 0.5 * NOISE_PX and err < 0.1 * err0
    # c, the annulus and the image size are the initial camera's
    assert (res.camera.c, res.camera.r_max_px, res.camera.width) == (initial.c, initial.r_max_px, initial.width)
    assert res.iterations > 0 and res.time_s > 0 and res.n_points == n
    assert res.sigma_px == pytest.approx(NOISE_PX, rel=0.25)
    # each method reaches its own optimum: no worse than the true camera on its own cost
    r_fit = calib.reprojection_residuals(res.camera, pts, uv)
    r_true = calib.reprojection_residuals(true, pts, uv)
    if method == "nelder-mead":
        assert np.abs(r_fit).sum() <= np.abs(r_true).sum() + 1e-6  # F_v, eq. 11
    elif "fixed" in options:
        assert (r_fit**2).sum() <= (r_true**2).sum() + 1e-9


def test_gtsam_five_free_fits_the_pixels_when_it_succeeds(initial: HyperbolicMirror) -> None:
    """All five free and no prior: the fit reaches the least-squares optimum in a few iterations,
    but on some data that optimum is no hyperbolic mirror (xi >= 1); that is refused, naming beta's
    remedies, never returned as a camera."""
    rng = np.random.default_rng(515)
    ok = refused = 0
    for _ in range(20):
        true = _true_camera(initial)
        pts, uv, noise = _data(true, rng, int(rng.integers(30, 101)))
        try:
            res = calibrate(pts, uv, initial, method="gtsam")
        except InputError as exc:
            assert "no hyperbolic mirror" in str(exc)
            refused += 1
            continue
        ok += 1
        assert res.iterations <= 10
        assert res.rms_px <= np.sqrt(np.mean(noise**2))  # the least-squares optimum
        assert abs(np.corrcoef(pts[:, 0], pts[:, 1])[0, 1]) < 1.0
    assert ok >= 12


def test_gtsam_standard_deviations_are_honest(initial: HyperbolicMirror) -> None:
    """50 seeded problems of 30-100 points: the truth lies within 3 reported sigma of every
    parameter in at least 95% of them, and the sigmas are not inflated either."""
    rng = np.random.default_rng(2718)
    beta_sigma = 0.01
    for options in ({"beta_sigma": beta_sigma}, {"fixed": ("beta",)}):
        inside, z2 = [], []
        for _ in range(50):
            beta = initial.beta + (rng.normal(0.0, beta_sigma) if "beta_sigma" in options else 0.0)
            true = _true_camera(initial, beta)
            pts, uv, _ = _data(true, rng, int(rng.integers(30, 101)))
            res = calibrate(pts, uv, initial, method="gtsam", **options)
            std = res.std.to_array()
            free = std > 0
            z = (res.params.to_array() - FloorParameters.of_camera(true).to_array())[free] / std[free]
            inside.append(bool(np.all(np.abs(z) <= 3.0)))
            z2.extend(z**2)
        assert np.mean(inside) >= 0.95, options
        assert 0.6 < np.mean(z2) < 1.5, options  # normalised errors have unit variance


def test_known_pixel_sigma_sets_the_covariance(initial: HyperbolicMirror) -> None:
    true = _true_camera(initial)
    pts, uv, _ = _data(true, np.random.default_rng(5), 60)
    est = calibrate(pts, uv, initial, fixed=("beta",))
    known = calibrate(pts, uv, initial, fixed=("beta",), pixel_sigma=1.0)
    assert_allclose(known.params.to_array(), est.params.to_array(), rtol=1e-9)
    assert_allclose(known.covariance, est.covariance / est.sigma_px**2, rtol=1e-6, atol=1e-14)
    assert known.std.beta == 0.0 and known.fixed == ("beta",)


def test_result_is_frozen(initial: HyperbolicMirror) -> None:
    true = _true_camera(initial)
    pts, uv, _ = _data(true, np.random.default_rng(6), 40)
    res = calibrate(pts, uv, initial, fixed=("beta",))
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.rms_px = 0.0  # type: ignore[misc]
    with pytest.raises(ValueError):
        res.covariance[0, 0] = 1.0
    text = res.summary()
    for name in calib.PARAMETER_NAMES:
        assert f"{name} = " in text
    assert "(fixed)" in text and "RMS" in text


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda p, u, c: calibrate(p[:3], u[:3], c), "at least"),
        (lambda p, u, c: calibrate(p, u[:-1], c), "shape"),
        (lambda p, u, c: calibrate(p, np.where(np.arange(len(u))[:, None] == 2, np.nan, u), c), "non-finite"),
        (lambda p, u, c: calibrate(p, u, c, method="simplex"), "valid methods"),  # type: ignore[arg-type]
        (lambda p, u, c: calibrate(p, u, c, fixed=("b",)), "valid names"),
        (lambda p, u, c: calibrate(p, u, c, fixed=calib.PARAMETER_NAMES), "nothing to calibrate"),
        (lambda p, u, c: calibrate(p, u, c, method="nelder-mead", beta_sigma=0.01), "gtsam"),
        (lambda p, u, c: calibrate(p, u, c, fixed=("beta",), beta_sigma=0.01), "fixed"),
        (lambda p, u, c: calibrate(p, u, c, pixel_sigma=-1.0), "pixel_sigma"),
    ],
)
def test_bad_input_is_refused(initial: HyperbolicMirror, call, match: str) -> None:
    true = _true_camera(initial)
    pts, uv, _ = _data(true, np.random.default_rng(7), 30)
    with pytest.raises(InputError, match=match):
        call(pts, uv, initial)


# ------------------------------------------------------------------ command line
def test_sample_points_file() -> None:
    cols = read_csv_table(SAMPLE, [Column(n) for n in ("X", "Y", "u", "v")])
    assert SAMPLE.read_text().splitlines()[0] == "X,Y,u,v"
    assert len(cols["X"]) >= 30


@pytest.mark.parametrize("method", ["gtsam", "nelder-mead"])
def test_calibrate_command(tmp_path: Path, capsys: pytest.CaptureFixture[str], method: str) -> None:
    out = tmp_path / "cal.yaml"
    assert (
        main(
            [
                "calibrate",
                str(SAMPLE),
                "--initial",
                str(DEFAULT),
                "--method",
                method,
                "--fix",
                "beta",
                "--output",
                str(out),
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "RMS" in text and "+-" in text and "h = " in text
    cam = load_camera(out)
    # the sample comes from h = 1.08 m, f = 315 px, centre (161.2, 118.7) (experiments/)
    assert cam.h == pytest.approx(1.08, abs=0.01) and cam.f == pytest.approx(315.0, abs=1.5)
    assert (cam.cx, cam.cy) == pytest.approx((161.2, 118.7), abs=0.2)


def test_calibrate_command_refuses_bad_points(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "points.csv"
    bad.write_text("X,Y,u,v\n1.0,0.0,200.0,120.0\n1.5,0.0,oops,120.0\n")
    assert main(["calibrate", str(bad), "--initial", str(DEFAULT)]) == 2
    err = capsys.readouterr().err.strip()
    assert str(bad) in err and "row 3" in err and "'u'" in err and len(err.splitlines()) == 1
