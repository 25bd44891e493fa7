"""Comparison, tables, plots and reports: numbers against independent sums, files that open."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from probdet.cli import main
from probdet.experiments.aggregate import aggregate
from probdet.experiments.cells import expand_cells
from probdet.experiments.compare import Compared, compare_experiment, write_results_markdown
from probdet.experiments.config import load_experiment
from probdet.experiments.plots import plot_bars, pr_points, write_plots
from probdet.experiments.report import write_report
from probdet.experiments.result_tables import entry, metric_table, pooled_entry
from probdet.experiments.results import CellOutcome, RunResult
from probdet.experiments.runner import RunOptions
from probdet.metrics.detection import prf

from .conftest import write_config

SWEPT = {
    "name": "swept",
    "scenarios": ["p2", "p4"],
    "methods": ["simple", "paper", {"method": "paper", "label": "paper_default"}, "probabilistic"],
    "seeds": [0, 1, 2],
    "duration_s": 1.0,
    "sweep": {"grid": {"probabilistic.confidence": [0.9, 0.99], "paper.epsilon_m": [0.05, 0.1, 0.2]}},
}


def _counts(cell) -> tuple[int, int, int]:
    """Synthetic (N_A, N_O, N_C) of a cell: a made-up function of its seed and sweep point."""
    point = dict(cell.variant.point)
    n_a = 40 + 10 * cell.data.seed
    tol = point.get("paper.epsilon_m", point.get("probabilistic.confidence", 0.5))
    n_c = int(n_a * min(1.0, 0.3 + tol)) - cell.data.seed
    return n_a, n_c + int(30 * (1 - tol)) + 3, n_c


@pytest.fixture
def synthetic(tmp_path):
    exp = load_experiment(write_config(tmp_path, SWEPT))
    outcomes = []
    for cell in expand_cells(exp):
        n_a, n_o, n_c = _counts(cell)
        R, P, F = prf(n_a, n_o, n_c)
        bins = {
            "edges_m": [0.0, 2.5, 5.0],
            "N_A": [n_a // 2, n_a - n_a // 2],
            "N_O": [n_o // 2, n_o - n_o // 2],
            "N_C": [n_c // 2, n_c - n_c // 2],
        }
        outcomes.append(
            CellOutcome(
                cell,
                "ok",
                {
                    "status": "ok",
                    "counts": {"N_A": n_a, "N_O": n_o, "N_C": n_c},
                    "metrics": {"R": R, "P": P, "F": F},
                    "range_bins": bins,
                },
            )
        )
    return exp, outcomes


def test_groups_summarise_seeds_and_pool_counts(synthetic):
    from scipy import stats

    exp, outcomes = synthetic
    cmp = aggregate(exp, outcomes)
    assert cmp.rows == ("p2", "p4")
    assert cmp.columns == (
        "simple",
        "paper epsilon_m=0.05",
        "paper epsilon_m=0.1",
        "paper epsilon_m=0.2",
        "paper_default",
        "probabilistic confidence=0.9",
        "probabilistic confidence=0.99",
    )
    g = cmp.group("p2", "paper epsilon_m=0.1")
    cells = [o.cell for o in outcomes if o.cell.data.scenario == "p2" and o.cell.variant.column == g.column]
    F = np.array([prf(*(_counts(c)[i] for i in (0, 1, 2)))[2] for c in cells])
    lo, hi = stats.t.interval(0.95, len(F) - 1, loc=F.mean(), scale=stats.sem(F))
    assert g.stats["F"].mean == pytest.approx(F.mean(), abs=1e-12)
    assert (g.stats["F"].lo, g.stats["F"].hi) == pytest.approx((max(lo, 0.0), min(hi, 1.0)), abs=1e-12)
    sums = np.sum([_counts(c) for c in cells], axis=0)
    assert g.counts == {"N_A": sums[0], "N_O": sums[1], "N_C": sums[2]}
    assert g.pooled["R"] == pytest.approx(sums[2] / sums[0], abs=1e-12)
    assert pooled_entry(g, "R") == f"{sums[2] / sums[0]:.2f} ({sums[2]}/{sums[0]})"
    # the paper's published numbers appear where they exist (Table 3, pattern 2: F 0.77), for the
    # paper's method at its own setting (not at other sweep points)
    assert entry(cmp.group("p2", "paper_default"), "F").endswith("· paper 0.77")
    assert "paper" not in entry(g, "F")
    assert "paper" not in entry(cmp.group("p2", "probabilistic confidence=0.9"), "F")
    table = metric_table(cmp, "P")
    assert table[0][0] == "scenario" and [r[0] for r in table[1:]] == ["p2", "p4"]
    assert table[2][5].endswith("· paper 0.59")  # Table 3, pattern 4


def test_pr_points_pool_each_sweep_value_over_scenarios_and_seeds(synthetic):
    exp, outcomes = synthetic
    pts = pr_points(aggregate(exp, outcomes))
    assert [p[0] for p in pts["paper"]] == [0.05, 0.1, 0.2]
    assert [p[0] for p in pts["probabilistic"]] == [0.9, 0.99]
    assert [p[0] for p in pts["simple"]] == [None] and [p[0] for p in pts["paper_default"]] == [None]
    for value, R, P in pts["paper"]:
        mine = [_counts(o.cell) for o in outcomes if dict(o.cell.variant.point).get("paper.epsilon_m") == value]
        n_a, n_o, n_c = np.sum(mine, axis=0)
        assert (R, P) == pytest.approx((n_c / n_a, n_c / n_o), abs=1e-12)


def test_plots_and_the_results_markdown_are_written(synthetic, tmp_path):
    exp, outcomes = synthetic
    cmp = aggregate(exp, outcomes)
    figs = write_plots(cmp, tmp_path / "plots")
    names = [p.name for _, p in figs]
    assert names == [
        "bars_F.png",
        "pr_curves.png",
        "f_vs_range.png",
        "F_vs_probabilistic_confidence.png",
        "F_vs_paper_epsilon_m.png",
    ]
    for _, p in figs:
        img = cv2.imread(str(p))
        assert img is not None and img.shape[0] > 200 and img.shape[1] > 300
    run = RunResult(
        experiment=exp,
        out_dir=tmp_path,
        outcomes=tuple(outcomes),
        computed=0,
        reused=len(outcomes),
        simulated=0,
        wall_s=0.0,
    )
    md = write_results_markdown(tmp_path / "docs" / "results.md", [Compared(run, cmp, tuple(figs))], command="x")
    text = md.read_text()
    assert "## swept" in text and "Regenerate with `x`" in text
    links = [line[line.index("](") + 2 : -1] for line in text.splitlines() if line.startswith("![")]
    assert links == [f"results/swept/{n}" for n in names]
    assert all((md.parent / link).is_file() for link in links)


def test_a_sim_sweep_plots_against_the_data_change(tmp_path):
    doc = {
        "name": "noise",
        "scenarios": ["p2"],
        "methods": ["paper", "probabilistic"],
        "seeds": [0, 1],
        "sweep": {"parameter": "sim.pixel_noise_sigma", "values": [0, 4, 8]},
    }
    exp = load_experiment(write_config(tmp_path, doc))
    outcomes = []
    for cell in expand_cells(exp):
        k = dict(cell.data.sim_point)["sim.pixel_noise_sigma"]
        n_a, n_c = 50, 50 - 5 * k - cell.data.seed
        outcomes.append(
            CellOutcome(
                cell,
                "ok",
                {
                    "counts": {"N_A": n_a, "N_O": n_c + 5, "N_C": n_c},
                    "metrics": dict(zip("RPF", prf(n_a, n_c + 5, n_c), strict=True)),
                },
            )
        )
    cmp = aggregate(exp, outcomes)
    assert cmp.rows == ("p2 · pixel_noise_sigma=0", "p2 · pixel_noise_sigma=4", "p2 · pixel_noise_sigma=8")
    assert cmp.columns == ("paper", "probabilistic")
    means = [cmp.group(r, "paper").stats["R"].mean for r in cmp.rows]
    assert means == pytest.approx([0.99, 0.59, 0.19], abs=1e-12)  # (50 - 5k - 0.5) / 50
    names = [p.name for _, p in write_plots(cmp, tmp_path / "plots")]
    assert names == ["bars_F.png", "F_vs_sim_pixel_noise_sigma.png"]  # no range bins, no method sweep


def test_compare_runs_nothing_new_and_draws_the_overlay_strip(reference, capsys):
    exp, ref = reference
    c = compare_experiment(exp, RunOptions(results_dir=ref.out_dir.parent, jobs=1))
    assert c.run.reused == 4 and c.run.computed == 0
    write_report(c.run, figures=c.figures)
    names = [p.name for _, p in c.figures]
    assert names == ["bars_F.png", "f_vs_range.png", "overlay_strip.png"]
    strip = cv2.imread(str(ref.out_dir / "plots" / "overlay_strip.png"))
    assert strip.shape == (2 * 200, 6 * 200, 3)  # two methods x six frames
    report = (ref.out_dir / "report.md").read_text()
    for n in names:
        assert f"](plots/{n})" in report
    assert main(["compare", str(exp.source), "--results", str(ref.out_dir.parent), "--jobs", "1", "--no-plots"]) == 0
    out = capsys.readouterr().out
    assert "F: mean over 2 seeds and 95 % Student-t interval" in out
    f_row = next(
        line
        for line in out.splitlines()[out.splitlines().index(next(x for x in out.splitlines() if x.startswith("F: "))) :]
        if line.startswith("p2 ")
    )
    assert "paper 0.77" in f_row
    assert "tiny: 4 cells (0 run now, 4 reused, 0 failed" in out
    # --no-run tabulates what is done, and runs nothing even where cells are missing
    (ref.out_dir / "cells" / "p2--paper--s1" / "result.json").rename(ref.out_dir / "result.json.kept")
    try:
        assert main(["compare", str(exp.source), "--results", str(ref.out_dir.parent), "--no-run"]) == 0
        out = capsys.readouterr().out
        assert "(1 of 2 cells missing)" in out and "tiny: 4 cells (0 run now, 3 reused" in out
        assert not (ref.out_dir / "cells" / "p2--paper--s1" / "result.json").exists()
    finally:
        (ref.out_dir / "result.json.kept").rename(ref.out_dir / "cells" / "p2--paper--s1" / "result.json")


def test_no_run_on_an_empty_folder_names_no_report(reference, tmp_path, capsys):
    """--no-run with nothing done writes no report, and says so instead of naming one."""
    exp, _ = reference
    assert main(["compare", str(exp.source), "--results", str(tmp_path / "res"), "--no-run"]) == 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert last.endswith("(no cell done yet: no report written)") and "report.md" not in last
    assert not list((tmp_path / "res").rglob("report.md"))


def test_nan_metrics_are_left_out_of_the_mean(synthetic):
    exp, outcomes = synthetic
    first = outcomes[0]
    nothing = CellOutcome(
        first.cell,
        "ok",
        {**first.result, "counts": {"N_A": 0, "N_O": 0, "N_C": 0}, "metrics": {"R": None, "P": None, "F": None}},
    )
    cmp = aggregate(exp, [nothing, *outcomes[1:]])
    g = cmp.group(first.cell.data.row, first.cell.variant.column)
    assert g.stats["F"].n == 2 and math.isfinite(g.stats["F"].mean)
    assert "(n=2)" in entry(g, "F")


def test_markdown_links_are_relative_to_the_file(tmp_path, synthetic):
    exp, outcomes = synthetic
    cmp = aggregate(exp, outcomes)
    figs = [plot_bars(cmp, "F", tmp_path / "elsewhere" / "plots" / "bars_F.png")]
    run = RunResult(
        experiment=exp, out_dir=tmp_path, outcomes=tuple(outcomes), computed=0, reused=0, simulated=0, wall_s=0.0
    )
    md = write_results_markdown(tmp_path / "a" / "b" / "res.md", [Compared(run, cmp, tuple(figs))])
    assert "](res/swept/bars_F.png)" in md.read_text()
    assert Path(tmp_path / "a" / "b" / "res" / "swept" / "bars_F.png").is_file()


def test_the_shipped_figures_are_owned_by_compare_so_make_results_can_rewrite_them():
    """docs/results/ carries the marker of its writer: without it, make_results.py refuses to write there.

    Every file in it must be listed (an unlisted figure would make the next regeneration refuse too).
    """
    from probdet.io.output_dirs import MARKER, read_marker

    folder = Path(__file__).resolve().parents[2] / "docs" / "results"
    marker = read_marker(folder)
    assert marker is not None and marker["command"] == "compare" and marker["complete"]
    present = sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file() and p.name != MARKER)
    assert present == sorted(marker["files"])
