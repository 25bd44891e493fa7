"""E1 and E2 (paper eqs. 13, 14) on hand-made labels, exactly as FORMATS.md defines them."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from probdet.cli import main
from probdet.errors import InputError
from probdet.metrics.partner import chosen_person, score_partners

NOBODY, MISSING = -1, -2


NAN2 = [np.nan, np.nan]


def test_hand_made_labels():
    # 8 steps, people p0 (at cell (1, 14), floor point (0.5, 0.6)) and p1 (at (0, 3), (-0.3, -0.1),
    # absent at steps 6-7)
    pb = np.array([[1] * 8, [0] * 6 + [-1, -1]])
    ps = np.array([[14] * 8, [3] * 6 + [-1, -1]])
    pxy = np.array([[[0.5, 0.6]] * 8, [[-0.3, -0.1]] * 6 + [NAN2, NAN2]])
    lab = np.array([[0, 0, 0, 1, 1, NOBODY, 0, 0], [0, 0, 1, 1, 1, NOBODY, 0, MISSING]])
    rb = np.array([1, 1, 1, 0, -1, 0, 2, 1])
    rs = np.array([14, 13, 14, 3, -1, 3, 0, 14])
    # the robot's estimated positions: step 1 is in the neighbouring sector but 0.2 m from p0;
    # step 3 is 0.7 m from p1 (nobody at person level); step 6 is 0.4 m from p0
    rxy = np.array([[0.5, 0.5], [0.6, 0.75], [0.5, 0.6], [0.4, -0.1], NAN2, [-0.3, 0.0], [0.5, 1.0], [0.5, 0.6]])
    s = score_partners(
        robot_band=rb,
        robot_sector=rs,
        robot_xy_m=rxy,
        label_partner=lab,
        person_band=pb,
        person_sector=ps,
        person_xy_m=pxy,
    )
    # T_lab: steps 0, 1, 3, 4, 6 agree on a partner (2 disagrees, 5 is nobody, 7 has a missing label)
    assert s.T_lab == 5
    # person level: step 0 (p0 0.1 m away), 1 (p0 0.18 m away) and 6 (p0 0.4 m away); 3 chooses nobody
    # (0.7 m), 4 selects nobody
    assert s.T_rob == 3
    # T_out: every step but 4; T_exist: 0, 1, 2, 5, 6, 7 choose somebody (3 nobody within 0.5 m)
    assert (s.T_out, s.T_exist) == (7, 6)
    assert s.E1 == pytest.approx(3 / 5) and s.E2 == pytest.approx(6 / 7)
    # cell level: step 0 (p0 in (1, 14)) and 3 (p1 in (0, 3)); 1 is the neighbouring sector, 6 an empty cell
    assert (s.T_rob_cell, s.T_exist_cell) == (2, 5)
    assert s.E1_cell == pytest.approx(2 / 5) and s.E2_cell == pytest.approx(5 / 7)
    assert s.as_dict()["E1"] == 0.6 and s.as_dict()["E1_cell"] == 0.4


def test_the_chosen_person_is_the_nearest_within_half_a_metre():
    people = np.array([[[1.0, 0.0]] * 3, [[1.3, 0.0]] * 3])  # two people 0.3 m apart
    robot = np.array([[1.2, 0.0], [1.0, 0.49], [1.0, 0.51]])
    assert chosen_person(robot, people).tolist() == [1, 0, -1]
    assert chosen_person(robot, np.zeros((0, 3, 2))).tolist() == [-1, -1, -1]
    assert chosen_person(robot, people, match_m=0.15).tolist() == [1, -1, -1]
    with pytest.raises(InputError, match="person_xy_m"):
        chosen_person(robot, people[:, :2])


def test_three_labelers_must_all_agree_and_empty_ratios_are_nan():
    lab = np.array([[0, 0], [0, 0], [0, NOBODY]])
    pb, ps, pxy = np.array([[1, 1]]), np.array([[5, 5]]), np.array([[[0.3, 0.8], [0.3, 0.8]]])
    s = score_partners(
        robot_band=np.array([1, 1]),
        robot_sector=np.array([5, 5]),
        robot_xy_m=np.array([[0.3, 0.8], [0.3, 0.8]]),
        label_partner=lab,
        person_band=pb,
        person_sector=ps,
        person_xy_m=pxy,
    )
    assert (s.T_lab, s.T_rob, s.T_rob_cell) == (1, 1, 1)
    s = score_partners(
        robot_band=np.array([-1, -1]),
        robot_sector=np.array([-1, -1]),
        robot_xy_m=np.full((2, 2), np.nan),
        label_partner=np.full((2, 2), NOBODY),
        person_band=pb,
        person_sector=ps,
        person_xy_m=pxy,
    )
    assert math.isnan(s.E1) and math.isnan(s.E2) and s.as_dict()["E2"] is None
    assert math.isnan(s.E1_cell) and s.as_dict()["E2_cell"] is None
    with pytest.raises(InputError, match="two or more labelers"):
        score_partners(
            robot_band=np.array([1]),
            robot_sector=np.array([5]),
            robot_xy_m=np.array([[0.3, 0.8]]),
            label_partner=np.array([[0]]),
            person_band=pb[:, :1],
            person_sector=ps[:, :1],
            person_xy_m=pxy[:, :1],
        )


def test_evaluate_partner_command(tmp_path: Path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    (run / "interaction.yaml").write_text("format: probdet-interaction/1\nname: m\nduration_s: 3\nstep_s: 1\n")
    (run / "events.csv").write_text("t,function,bearing_deg,range_m,stimulus\n")
    # p1 stands at 30 deg, 0.8 m (personal, sector centre 30); p2 walks in at -90 deg
    (run / "people.csv").write_text(
        "t,person_id,bearing_deg,range_m\n"
        + "".join(f"{t},p1,31,0.8\n" for t in range(4))
        + "2,p2,-90,2.0\n3,p2,-90,1.0\n"
    )
    (run / "labels.csv").write_text(
        "t,labeler,partner_id\n" + "".join(f"{t},A,p1\n{t},B,{'p1' if t != 1 else ''}\n" for t in range(4))
    )
    partners = tmp_path / "partners.csv"
    partners.write_text(
        "t,band,sector_deg,bearing_deg,range_m,friendliness\n0,personal,30,31,0.8,1\n"
        "2,social,-90,-90,2,0.5\n3,personal,15,20,0.8,1\n"
    )  # step 1 missing: nobody
    assert main(["evaluate-partner", str(run), str(partners), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    # person level: step 0 chooses p1 (the reported position is p1's), step 2 p2 (not the agreed
    # partner), step 3 p1 again (reported at 20 deg, 0.15 m from p1, though its sector, 15 deg,
    # does not hold p1); cell level: only step 0 holds the partner, steps 0 and 2 hold somebody
    assert out == {
        "T_lab": 3,
        "T_rob": 2,
        "T_out": 3,
        "T_exist": 3,
        "E1": round(2 / 3, 6),
        "E2": 1.0,
        "T_rob_cell": 1,
        "T_exist_cell": 2,
        "E1_cell": round(1 / 3, 6),
        "E2_cell": round(2 / 3, 6),
        "step_s": 1.0,
        "n_steps": 4,
    }
    assert main(["evaluate-partner", str(run), str(partners)]) == 0
    assert "E1=0.667 E2=1.000" in (text := capsys.readouterr().out) and "E1_cell=0.333 E2_cell=0.667" in text
    (run / "labels.csv").unlink()
    assert main(["evaluate-partner", str(run), str(partners)]) == 2
    assert "no labels.csv" in capsys.readouterr().err


def _four_step_run(tmp_path: Path) -> tuple[Path, Path]:
    """A 4-step interaction run whose two labelers choose p1 at every step, and a partners file (no people.csv)."""
    run = tmp_path / "run"
    run.mkdir()
    (run / "interaction.yaml").write_text("format: probdet-interaction/1\nname: m\nduration_s: 3\nstep_s: 1\n")
    (run / "events.csv").write_text("t,function,bearing_deg,range_m,stimulus\n")
    (run / "labels.csv").write_text("t,labeler,partner_id\n" + "".join(f"{t},A,p1\n{t},B,p1\n" for t in range(4)))
    partners = tmp_path / "partners.csv"
    partners.write_text("t,band,sector_deg,bearing_deg,range_m,friendliness\n0,personal,30,31,0.8,1\n")
    return run, partners


@pytest.mark.parametrize(
    "samples, expect",
    [
        ("".join(f"{t},p1,31,0.8\n" for t in range(3)), "p1, labelled the partner at t=3.00 s"),  # cut short
        ("0,p1,31,0.8\n3,p1,31,0.8\n", "p1, labelled the partner at t=1.00 s"),  # a gap of 3 steps
    ],
)
def test_evaluate_partner_refuses_people_that_miss_a_labelled_partner(tmp_path: Path, capsys, samples, expect):
    run, partners = _four_step_run(tmp_path)
    (run / "people.csv").write_text("t,person_id,bearing_deg,range_m\n" + "".join(f"{t},p1,31,0.8\n" for t in range(4)))
    assert main(["evaluate-partner", str(run), str(partners)]) == 0
    capsys.readouterr()
    (run / "people.csv").write_text("t,person_id,bearing_deg,range_m\n" + samples)
    assert main(["evaluate-partner", str(run), str(partners)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "people.csv: " in err and expect in err, err
    assert "people.csv must sample each person at least every step" in err


def test_a_person_is_not_placed_inside_a_gap_of_their_samples():
    from probdet.io.interaction_truth import People, people_positions

    people = People(
        t=np.array([0.0, 1.0, 4.0, 5.0]),
        person_id=np.array(["p"] * 4, dtype=object),
        bearing_rad=np.zeros(4),
        range_m=np.array([1.0, 2.0, 2.0, 1.0]),
    )
    steps = np.arange(6.0)
    _, _, r_all = people_positions(people, steps)
    _, _, r_gap = people_positions(people, steps, max_gap_s=1.5)
    np.testing.assert_allclose(r_all, [[1, 2, 2, 2, 2, 1]])
    np.testing.assert_allclose(r_gap, [[1, 2, np.nan, np.nan, 2, 1]])  # on the gap's samples themselves: placed
    # beyond the ends, a step within half the person's sampling interval takes the nearest sample, as a step
    # between two samples is never farther from one
    late = People(t=np.array([0.6, 1.4, 2.2, 2.5]), person_id=np.array(["p"] * 4, dtype=object),
                  bearing_rad=np.zeros(4), range_m=np.array([1.0, 1.8, 2.6, 2.9]))  # fmt: skip
    _, _, r_end = people_positions(late, np.arange(4.0), max_gap_s=1.5)
    np.testing.assert_allclose(r_end, [[np.nan, 1.4, 2.4, np.nan]])  # step 0 is 0.6 s early (0.4 allowed), 3 0.5 s late
    _, _, r_end = people_positions(late, np.array([0.25, 2.6, 2.7]), max_gap_s=1.5)
    np.testing.assert_allclose(r_end, [[1.0, 2.9, np.nan]])  # 0.35 s before 0.6 (0.4 allowed); 0.1 after 2.5 (0.15)
    once = People(t=np.array([0.32]), person_id=np.array(["p"], dtype=object), bearing_rad=np.zeros(1),
                  range_m=np.ones(1))  # fmt: skip
    _, _, r_once = people_positions(once, np.array([0.0, 0.3, 0.4, 0.5]), max_gap_s=0.15)
    np.testing.assert_allclose(r_once, [[np.nan, 1.0, np.nan, np.nan]])  # sampled once: half the allowed gap


def test_people_sampled_between_the_steps_are_accepted(tmp_path: Path, capsys):
    run, partners = _four_step_run(tmp_path)
    ten_hz = "".join(f"{0.05 + 0.1 * i:.2f},p1,31,0.8\n" for i in range(30))  # 0.05 .. 2.95 s: no sample on a step
    (run / "people.csv").write_text("t,person_id,bearing_deg,range_m\n" + ten_hz)
    assert main(["evaluate-partner", str(run), str(partners), "--json"]) == 0, capsys.readouterr().err
    assert json.loads(capsys.readouterr().out)["T_lab"] == 4
    # nobody about and nobody labelled: the robot's one selection chose nobody
    (run / "people.csv").write_text("t,person_id,bearing_deg,range_m\n")
    (run / "labels.csv").write_text("t,labeler,partner_id\n" + "".join(f"{t},A,\n{t},B,\n" for t in range(4)))
    assert main(["evaluate-partner", str(run), str(partners), "--json"]) == 0, capsys.readouterr().err
    got = json.loads(capsys.readouterr().out)
    assert (got["T_lab"], got["T_out"], got["T_exist"], got["E2"], got["T_exist_cell"]) == (0, 1, 0, 0.0, 0)
