"""A short rendered randomised sequence: the reader's checks, scenario.yaml, byte-identical per seed."""

from __future__ import annotations

from probdet.cli import main
from probdet.io.sequence import read_sequence
from probdet.io.yamlio import load_yaml
from probdet.sim.random_draw import draw_factors


def test_a_short_random_sequence_passes_the_reader_and_is_reproducible(tmp_path, capsys):
    for name in ("a", "b"):
        assert main(["simulate", "random", "--seed", "3", "--duration", "0.3", "--output", str(tmp_path / name)]) == 0
    seq = read_sequence(tmp_path / "a")  # odometry plausibility, annulus inside the image and below the horizon
    assert len(seq) == 9 and seq.name == "random"
    assert load_yaml(tmp_path / "a" / "scenario.yaml") == draw_factors(3)
    files = sorted(p.relative_to(tmp_path / "a") for p in (tmp_path / "a").rglob("*") if p.is_file())
    assert any(str(f) == "scenario.yaml" for f in files)
    for f in files:
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes(), f
    assert main(["simulate", "--list"]) == 0
    assert "\nrandom " in "\n" + capsys.readouterr().out
