"""The paper's friendliness space map, eqs. 1-5, against hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from probdet.partner.friendliness import (
    comfort_degree,
    existence,
    friendliness,
    function_bands,
    hed,
    initial_state,
    mark,
    run_paper,
    touched_sector,
)
from probdet.partner.map_cells import Cells
from probdet.partner.model import FUNCTIONS, Events, SensorModel

CELLS = Cells.default()
MODEL = SensorModel()
D = MODEL.paper.damping_per_s  # tactile 0.3, speech 0.5, sound 0.5, face 0.2
J = {k: k + 12 for k in range(-12, 12)}  # sector number k -> array index


def events(rows: list[tuple[float, str, float, float, int]]) -> Events:
    """Events from (t, function, bearing_deg, range_m, stimulus) rows."""
    t, f, b, r, s = zip(*rows, strict=True)
    return Events(
        t=np.array(t, float),
        function=np.array([FUNCTIONS.index(x) for x in f]),
        bearing_rad=np.deg2rad(np.array(b, float)),
        range_m=np.array(r, float),
        stimulus=np.array(s),
    )


def state_after(ev: Events):
    bands = function_bands(CELLS, MODEL.functions, MODEL.paper.band_cover_fraction)
    st = initial_state(CELLS)
    for i in range(len(ev)):
        st = mark(st, ev, i, CELLS, MODEL, bands)
    return st


def test_effective_areas_reproduce_table_1():
    bands = function_bands(CELLS, MODEL.functions)
    # rows tactile, speech, sound, face; columns intimate, personal, social, public
    assert bands.astype(int).tolist() == [[1, 0, 0, 0], [1, 1, 0, 0], [1, 1, 1, 0], [1, 1, 1, 1]]


def test_eq1_decays_from_one_after_known_times():
    last = np.full((4, 1, 2), -np.inf)
    last[3, 0, 0] = 2.0  # face marked at t = 2 s
    last[2, 0, 0] = 6.0  # sound marked at t = 6 s
    L = hed(last, 7.0, D.array())
    assert_allclose(L[3, 0, 0], math.exp(-0.2 * 5.0), rtol=1e-12)
    assert_allclose(L[2, 0, 0], math.exp(-0.5 * 1.0), rtol=1e-12)
    assert L[3, 0, 1] == 0.0 and L[0, 0, 0] == 0.0  # never marked
    assert_allclose(hed(last, 2.0, D.array())[3, 0, 0], 1.0)  # renewed: exp(0)
    # eq. 2 sums the functions
    assert_allclose(existence(L)[0, 0], math.exp(-1.0) + math.exp(-0.5), rtol=1e-12)


def test_eq3_picks_the_touched_sides_highest_hed_cell():
    E = np.zeros(24)
    E[J[2]] = 0.9  # 30 deg
    E[J[4]] = 0.5  # 60 deg
    E[J[-6]] = 3.0  # -90 deg: highest, but on the other side of the robot
    assert touched_sector(E, math.radians(45.0), CELLS, math.radians(45.0)) == J[2]
    # ties go to the sector nearest the touched sensor
    assert touched_sector(np.zeros(24), math.radians(45.0), CELLS, math.radians(45.0)) == J[3]
    assert touched_sector(np.ones(24), math.radians(-90.0), CELLS, math.radians(45.0)) == J[-6]


@pytest.mark.parametrize("nu", [1.0, -1.0])
def test_eq4_sign_follows_the_stimulus(nu):
    t0 = np.full((4, 24), -np.inf)
    t0[0, 3] = 3.0
    nus = np.zeros((4, 24))
    nus[0, 3] = nu
    C = comfort_degree(t0, nus, 8.0, 0.1)
    assert_allclose(C[0, 3], nu * math.exp(-0.1 * 5.0), rtol=1e-12)
    assert np.count_nonzero(C) == 1


def test_eq5_weights_comfort_above_existence():
    E = np.array([[1.0, 0.5]])
    C = np.array([[0.0, 0.5]])
    assert_allclose(friendliness(E, C, 1.0, 2.0), [[1.0, 1.5]])
    # with W_C > W_L a fresh pat outweighs more existence evidence elsewhere
    assert friendliness(E, C, 1.0, 2.0).argmax() == 1 and friendliness(E, C, 2.0, 1.0).argmax() == 0
    with pytest.raises(ValueError, match="W_C"):
        type(MODEL.paper)(W_L=2.0, W_C=1.0)


def test_which_cells_each_function_marks():
    ev = events(
        [
            (1.0, "face", 30.0, 0.8, 0),
            (1.0, "sound", -60.0, math.nan, 0),
            (1.0, "speech", math.nan, math.nan, 0),
            (1.0, "tactile", 90.0, math.nan, 1),
        ]
    )
    st = state_after(ev)
    marked = np.isfinite(st.last_mark_s)
    assert np.argwhere(marked[3]).tolist() == [[1, J[2]]]  # face: its own cell
    assert np.argwhere(marked[2]).tolist() == [[0, J[-4]], [1, J[-4]], [2, J[-4]]]  # sound: its sector to 3 m
    assert marked[1].sum() == 48 and marked[1][:2].all()  # speech: all of intimate and personal
    assert np.flatnonzero(marked[0][0]).tolist() == [J[k] for k in range(3, 10)]  # touch: 45 .. 135 deg
    assert marked[0][1:].sum() == 0


def test_run_paper_matches_a_hand_computed_step():
    # a face at 30 deg, 0.45 m (intimate), then a pat on the 45-deg sensor
    ev = events([(1.0, "face", 30.0, 0.45, 0), (1.5, "tactile", 45.0, math.nan, 1)])
    track = run_paper(ev, CELLS, MODEL, np.array([0.0, 1.0, 2.0]))
    assert track.band.tolist() == [-1, -1, 0]  # a lone face (I = 1) stays under the 1.2 threshold
    assert track.sector[2] == J[2]  # eq. 3 credits the intimate cell the face was seen in
    E = math.exp(-0.2 * 1.0) + math.exp(-0.3 * 0.5)  # face + tactile HED at t = 2
    C = math.exp(-0.1 * 0.5)
    assert_allclose(track.friendliness[2], 1.0 * E + 2.0 * C, rtol=1e-12)
    assert_allclose(np.rad2deg(track.bearing_rad[2]), 30.0)  # the face located in the cell
    assert_allclose(track.range_m[2], 0.45)


def test_a_hit_makes_the_touched_cell_unfriendly():
    ev = events(
        [
            (1.0, "face", 30.0, 0.45, 0),
            (1.0, "face", -90.0, 0.8, 0),
            (1.0, "sound", -90.0, math.nan, 0),
            (1.5, "tactile", 45.0, math.nan, -1),
        ]
    )
    track = run_paper(ev, CELLS, MODEL, np.array([2.0]), explain=True, maps=True)
    assert (track.band[0], track.sector[0]) == (1, J[-6])  # the other person, not the teaser
    I = track.maps[0]
    assert I[0, J[2]] < 0  # E - 2 C < 0 at the hit cell
    assert "face" in track.explanations[0] and "sound" in track.explanations[0]
