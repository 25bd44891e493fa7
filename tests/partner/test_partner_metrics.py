"""E1 and E2 (paper eqs. 13, 14) on hand-made labels, exactly as FORMATS.md defines them."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from probdet.cli import main
from probdet.errors import InputError
from probdet.metrics.partner import score_partners

NOBODY, MISSING = -1, -2


def test_hand_made_labels():
    # 8 steps, people p0 (at cell (1, 14)) and p1 (at (0, 3), absent at steps 6-7)
    pb = np.array([[1] * 8, [0] * 6 + [-1, -1]])
    ps = np.array([[14] * 8, [3] * 6 + [-1, -1]])
    lab = np.array(
        [
            [0, 0, 0, 1, 1, NOBODY, 0, 0],
            [0, 0, 1, 1, 1, NOBODY, 0, MISSING],
        ]
    )
    rb = np.array([1, 1, 1, 0, -1, 0, 2, 1])
    rs = np.array([14, 13, 14, 3, -1, 3, 0, 14])
    s = score_partners(robot_band=rb, robot_sector=rs, label_partner=lab, person_band=pb, person_sector=ps)
    # T_lab: steps 0, 1, 3, 4, 6 agree on a partner (2 disagrees, 5 is nobody, 7 has a missing label)
    assert s.T_lab == 5
    # T_rob: step 0 (p0 in (1, 14)) and 3 (p1 in (0, 3)); 1 is the neighbouring sector, 4 selects nobody,
    # 6 selects an empty cell
    assert s.T_rob == 2
    # T_out: every step but 4; T_exist: 0, 2, 3, 5, 7 hold somebody
    assert (s.T_out, s.T_exist) == (7, 5)
    assert s.E1 == pytest.approx(2 / 5) and s.E2 == pytest.approx(5 / 7)
    assert s.as_dict()["E1"] == 0.4


def test_three_labelers_must_all_agree_and_empty_ratios_are_nan():
    lab = np.array([[0, 0], [0, 0], [0, NOBODY]])
    pb, ps = np.array([[1, 1]]), np.array([[5, 5]])
    s = score_partners(
        robot_band=np.array([1, 1]),
        robot_sector=np.array([5, 5]),
        label_partner=lab,
        person_band=pb,
        person_sector=ps,
    )
    assert (s.T_lab, s.T_rob) == (1, 1)
    s = score_partners(
        robot_band=np.array([-1, -1]),
        robot_sector=np.array([-1, -1]),
        label_partner=np.full((2, 2), NOBODY),
        person_band=pb,
        person_sector=ps,
    )
    assert math.isnan(s.E1) and math.isnan(s.E2) and s.as_dict()["E2"] is None
    with pytest.raises(InputError, match="two or more labelers"):
        score_partners(
            robot_band=np.array([1]),
            robot_sector=np.array([5]),
            label_partner=np.array([[0]]),
            person_band=pb[:, :1],
            person_sector=ps[:, :1],
        )


def test_evaluate_partner_command(tmp_path: Path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    (run / "interaction.yaml").write_text(
        "format: probdet-interaction/1\nname: m\nduration_s: 3\nstep_s: 1\n"
    )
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
    assert out == {
        "T_lab": 3,
        "T_rob": 1,
        "T_out": 3,
        "T_exist": 2,
        "E1": round(1 / 3, 6),
        "E2": round(2 / 3, 6),
        "step_s": 1.0,
        "n_steps": 4,
    }
    assert main(["evaluate-partner", str(run), str(partners)]) == 0
    assert "E1=0.333 E2=0.667" in capsys.readouterr().out
    (run / "labels.csv").unlink()
    assert main(["evaluate-partner", str(run), str(partners)]) == 2
    assert "no labels.csv" in capsys.readouterr().err
