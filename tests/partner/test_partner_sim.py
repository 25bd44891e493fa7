"""The interaction simulator: determinism, effective areas, roles, labelers; the commands end to end."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest

from probdet.cli import main
from probdet.io.interaction import read_interaction
from probdet.partner.model import FACE, FUNCTIONS, SOUND, SPEECH, TACTILE, SensorModel
from probdet.sim.interaction_generator import DT_S, FIXED_SCENARIOS, INTERACTION_SCENARIOS, generate_interaction

RANGE = {k: getattr(SensorModel().functions, FUNCTIONS[k]).range_m for k in range(4)}


def test_same_seed_gives_identical_files(tmp_path: Path):
    fn = INTERACTION_SCENARIOS["interaction_default"]
    a, b, c = fn(3, tmp_path / "a"), fn(3, tmp_path / "b"), fn(4, tmp_path / "c")
    names = sorted(p.name for p in a.iterdir())
    assert names == ["events.csv", "interaction.yaml", "labels.csv", "people.csv"]
    for n in names:
        assert (a / n).read_bytes() == (b / n).read_bytes(), n
    assert (a / "events.csv").read_bytes() != (c / "events.csv").read_bytes()
    run = read_interaction(a)  # what it writes, the reader accepts
    assert 60.0 <= run.meta.duration_s <= 120.0 and run.meta.step_s == 1.0
    # in memory, the same run to the files' rounding
    mem = generate_interaction("interaction_default", 3).as_run(a)
    assert mem.meta == run.meta and len(mem.events) == len(run.events)
    np.testing.assert_allclose(mem.events.t, run.events.t, atol=1e-6)
    np.testing.assert_allclose(mem.events.range_m, run.events.range_m, atol=1e-3, equal_nan=True)


# sha-256 (first 32 hex digits) over the file names and bytes of each scenario's directory for seed 0, as the
# simulator wrote them when its scenarios became data: a change of the simulated logs must be deliberate
PINNED_SEED0 = {
    "interaction_default": "ca3fe3deb224ae70a6a2415d056aeccd",
    "interaction_passers_by": "2b7233606b4237afb57aca776946978c",
    "interaction_teasing": "11ae09656704787faa0c39bf07fcdf79",
    "interaction_two_callers": "ea0e49a4bf33b032750110f69b99e325",
}


@pytest.mark.parametrize("name", sorted(PINNED_SEED0))
def test_the_simulated_logs_are_pinned(tmp_path: Path, name: str):
    root = INTERACTION_SCENARIOS[name](0, tmp_path / name)
    h = hashlib.sha256()
    for path in sorted(root.iterdir()):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    assert h.hexdigest()[:32] == PINNED_SEED0[name]


def test_every_scenario_is_pinned():
    assert sorted(PINNED_SEED0) == sorted(FIXED_SCENARIOS)


@pytest.mark.parametrize("name", sorted(FIXED_SCENARIOS))
def test_functions_fire_only_inside_their_effective_areas(name):
    for seed in (0, 1):
        sim = generate_interaction(name, seed)
        ev = sim.events
        assert 3 <= len(sim.roles) <= 5
        assert {SOUND, FACE} <= set(np.unique(ev.function).tolist())
        person = sim.source >= 0
        k = np.clip(np.round(ev.t / DT_S).astype(int), 0, sim.t_grid.size - 1)
        r = np.hypot(sim.x[sim.source[person], k[person]], sim.y[sim.source[person], k[person]])
        limit = np.array([RANGE[f] for f in ev.function[person]])
        assert np.all(np.isfinite(r)) and np.all(r <= limit + 1e-9)
        # false alarms stay in the areas too; no face is reported beyond the map by a false alarm
        fa = sim.source == -1
        assert np.all(ev.range_m[fa & (ev.function == FACE)] <= RANGE[FACE])
        # what each function measures (FORMATS.md): blanks where it does not
        assert np.all(np.isnan(ev.bearing_rad[ev.function == SPEECH]))
        assert np.all(np.isnan(ev.range_m[ev.function != FACE]))
        assert np.all((ev.stimulus != 0) == (ev.function == TACTILE))


def test_roles_and_labelers():
    teasing = generate_interaction("interaction_teasing", 0)
    assert teasing.roles.count("teaser") == 2 and "caller" in teasing.roles
    two = generate_interaction("interaction_two_callers", 0)
    assert two.roles.count("caller") == 2
    passers = generate_interaction("interaction_passers_by", 0)
    assert passers.roles.count("passer") >= 2
    same = []
    for sim in (teasing, two, passers):
        lab = sim.labels
        a = lab.partner_id[lab.labeler == "A"]
        b = lab.partner_id[lab.labeler == "B"]
        same.append(a == b)
        assert np.mean(a == b) > 0.8
        called = {p for p in np.concatenate([a, b]) if p}
        assert called and all(sim.roles[int(p[1:]) - 1] == "caller" for p in called)
    assert np.mean(np.concatenate(same)) < 1.0  # most of the time, not always


def test_uncomfortable_touches_come_from_teasers():
    sim = generate_interaction("interaction_teasing", 1)
    ev = sim.events
    touch = (ev.function == TACTILE) & (sim.source >= 0)
    roles = np.array([sim.roles[i] for i in sim.source[touch]])
    stim = ev.stimulus[touch]
    # the tactile function confuses 5 % of stimuli; most hits are the teasers', most pats the callers'
    assert np.mean(stim[roles == "teaser"] < 0) > 0.7 and np.mean(stim[roles == "caller"] > 0) > 0.7


@pytest.mark.parametrize("method", ["paper", "evidence"])
def test_simulate_partner_evaluate_end_to_end(tmp_path, capsys, method):
    run = tmp_path / "run"
    assert main(["simulate", "interaction_two_callers", "--seed", "1", "--output", str(run)]) == 0
    out = tmp_path / "partners.csv"
    assert main(["partner", str(run), "--method", method, "--output", str(out), "--explain"]) == 0
    printed = capsys.readouterr().out.splitlines()
    n_steps = len(read_interaction(run).steps_t)
    assert sum(line.startswith("t=") for line in printed) == n_steps
    assert main(["evaluate-partner", str(run), str(out)]) == 0
    line = capsys.readouterr().out
    e1 = float(line.split("E1=")[1].split()[0])
    e2 = float(line.split("E2=")[1].split()[0])
    assert 0.3 < e1 <= 1.0 and 0.3 < e2 <= 1.0  # finds the callers far more often than chance


def test_animation(tmp_path, capsys):
    pytest.importorskip("PIL")
    run = tmp_path / "run"
    run.mkdir()
    (run / "interaction.yaml").write_text("format: probdet-interaction/1\nname: a\nduration_s: 3\nstep_s: 1\n")
    (run / "events.csv").write_text(
        "t,function,bearing_deg,range_m,stimulus\n0.5,face,30,0.8,\n1.0,face,30,0.8,\n1.5,tactile,45,,comfortable\n"
    )
    (run / "people.csv").write_text("t,person_id,bearing_deg,range_m\n0,p1,30,0.8\n3,p1,31,0.8\n")
    gif = tmp_path / "map.gif"
    assert main(["partner", str(run), "--output", str(tmp_path / "p.csv"), "--animate", str(gif)]) == 0
    assert gif.read_bytes()[:6] in (b"GIF89a", b"GIF87a")
    assert not any(p.name.startswith(".") for p in tmp_path.iterdir())
    assert main(["partner", str(run), "--output", str(tmp_path / "p.csv"), "--animate", str(tmp_path / "m.mp4")]) == 2
    assert "can only write a .gif" in capsys.readouterr().err
