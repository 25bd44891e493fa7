"""``probdet partner``: choose the interaction partner at every step of an interaction log."""

from __future__ import annotations

import argparse
from contextlib import ExitStack
from pathlib import Path

import numpy as np

from probdet.errors import InputError
from probdet.io import interrupt
from probdet.io.atomic import atomic_path
from probdet.io.interaction import Interaction, read_interaction
from probdet.io.marks import mark_image
from probdet.io.outputs import IMAGE, Output, csv_header, target
from probdet.io.partners_file import PARTNER_HEADER, write_partners
from probdet.io.sensor_file import load_sensor_model
from probdet.metrics.partner_files import scored_positions
from probdet.partner import METHODS, run_method
from probdet.partner.model import PartnerTrack, SensorModel

NAME = "partner"
HELP = "find the person calling the robot in an interaction log (paper friendliness map or evidence grid)"
DESCRIPTION = """Run a partner-detection method over an interaction directory (FORMATS.md) and write
partners.csv: one row per step (t = k * step_s) with the chosen cell, the partner's estimated
bearing and range and the cell's friendliness, blank for nobody.

methods:
  paper     the paper's friendliness space map: HED (eqs. 1-2), touched cell (eq. 3),
            comfortable degree (eq. 4), friendliness (eq. 5)
  evidence  our decaying evidence grid: per-function inverse sensor models, free space and
            silence as negative evidence, signed comfort and engagement, hysteresis

--explain prints, per step, what made the chosen cell win; --animate draws the polar map
over time with the people's true positions (needs people.csv for the people; GIF through
matplotlib's Pillow writer). The sensor model defaults to the built-in one, which is
models/sensors/default.yaml.

example:
  probdet partner runs/int_s0 --method evidence --output runs/int_s0/partners.csv --explain
"""

INPUTS = ("run", "sensors")
OUTPUTS = (
    Output("output", "file", "partners CSV", csv_header(*PARTNER_HEADER)),
    Output("animate", "file", "GIF animation", IMAGE),
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("run", help="interaction directory (interaction.yaml, events.csv)")
    p.add_argument("--method", choices=METHODS, default="evidence", help="partner method (default evidence)")
    p.add_argument("--output", type=Path, required=True, help="partners.csv to write")
    p.add_argument("--sensors", type=Path, metavar="FILE", help="sensor model (models/sensors/*.yaml)")
    p.add_argument("--explain", action="store_true", help="print why each step's cell was chosen")
    p.add_argument("--animate", type=Path, metavar="OUT.gif", help="write an animation of the map")


def run(args: argparse.Namespace) -> int:
    if args.animate is not None and args.animate.suffix.lower() != ".gif":
        raise InputError(f"can only write a .gif, got {args.animate.name!r}", where="option '--animate'")
    output, animation = target(args, "output"), target(args, "animate")
    model = load_sensor_model(args.sensors) if args.sensors is not None else SensorModel()
    interaction = read_interaction(args.run)
    track = run_method(
        args.method,
        interaction.events,
        interaction.meta.cells,
        model,
        interaction.steps_t,
        explain=args.explain,
        maps=args.animate is not None,
    )
    with ExitStack() as stack:  # the GIF is rendered beside its name; both outputs move into place together
        if animation is not None:
            gif = stack.enter_context(atomic_path(animation, suffix=".partial.gif"))
            animate(interaction, track, gif, title=f"{interaction.meta.name}: {args.method}")
        interrupt.check()
        with interrupt.deferred():
            stack.close()
            write_partners(output, track, interaction.meta.cells)
    if args.explain and track.explanations is not None:
        for line in track.explanations:
            print(line)
    chosen = int(np.sum(track.band >= 0))
    print(f"wrote {args.output}: {len(track.t)} steps, a partner in {chosen}")
    if args.animate is not None:
        print(f"wrote {args.animate}")
    return 0


def animate(interaction: Interaction, track: PartnerTrack, path: Path, *, title: str = "", fps: float = 2.0) -> None:
    """Draw the friendliness map of every step as a GIF into ``path`` (a ``.gif`` name; not atomic:
    give a temporary file of :func:`probdet.io.atomic.atomic_path`), with probdet's mark.

    Cells coloured, the choice outlined, people dotted.

    Forward (+X) points up and left (+Y) to the left, so the picture reads like the robot's
    view from above. Needs ``track.maps`` and Pillow (a matplotlib dependency).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter

    if not PillowWriter.isAvailable():
        raise InputError("--animate needs Pillow (pip install pillow)", where="option '--animate'")
    if track.maps is None:
        raise ValueError("the track has no maps: run the method with maps=True")
    cells = interaction.meta.cells
    half = np.deg2rad(cells.sector_deg) / 2
    theta_edges = np.append(cells.sector_centres_rad - half, cells.sector_centres_rad[-1] + half)
    r_edges = np.asarray(cells.band_edges_m)
    if interaction.people is not None:
        ids, pb, pr = scored_positions(interaction, track.t)  # as scoring places them
    else:
        ids, pb, pr = (), np.zeros((0, len(track.t))), np.zeros((0, len(track.t)))
    lim = float(np.nanmax(np.abs(track.maps))) or 1.0
    fig = plt.figure(figsize=(5.5, 5.5))
    ax = fig.add_subplot(projection="polar")
    ax.set_theta_zero_location("N")
    ax.set_thetamin(-180.0)
    ax.set_thetamax(180.0)
    ax.set_ylim(0, r_edges[-1])
    ax.set_yticks(r_edges[1:])
    ax.set_xticks(np.deg2rad(np.arange(-180, 180, 45)))
    mesh = ax.pcolormesh(theta_edges, r_edges, track.maps[0], cmap="RdBu", vmin=-lim, vmax=lim, shading="flat")
    fig.colorbar(mesh, ax=ax, shrink=0.7, label="friendliness")
    dots = ax.scatter(np.zeros(len(ids)), np.zeros(len(ids)), c="k", s=18, zorder=3)
    names = [ax.text(0.0, 0.0, pid, fontsize=7, zorder=4) for pid in ids]
    (box,) = ax.plot([], [], color="gold", lw=2.5, zorder=5)
    head = ax.set_title(title, fontsize=9)

    def draw(k: int):
        mesh.set_array(track.maps[k].ravel())
        ok = np.isfinite(pr[:, k]) & (pr[:, k] <= r_edges[-1])
        dots.set_offsets(np.column_stack([np.where(ok, pb[:, k], 0.0), np.where(ok, pr[:, k], 0.0)]))
        dots.set_sizes(np.where(ok, 18.0, 0.0))
        for i, text in enumerate(names):
            text.set_position((pb[i, k], pr[i, k]) if ok[i] else (0.0, 0.0))
            text.set_visible(bool(ok[i]))
        b, s = int(track.band[k]), int(track.sector[k])
        if b >= 0:
            th = np.linspace(theta_edges[s], theta_edges[s + 1], 8)
            box.set_data(
                np.r_[th, th[::-1], th[0]], np.r_[np.full(8, r_edges[b]), np.full(8, r_edges[b + 1]), r_edges[b]]
            )
        else:
            box.set_data([], [])
        head.set_text(f"{title}  t={track.t[k]:g} s  " + (cells.label(b, s) if b >= 0 else "nobody"))
        return (mesh, dots, box, head, *names)

    anim = FuncAnimation(fig, draw, frames=len(track.t), blit=False)
    try:
        anim.save(path, writer=PillowWriter(fps=fps))
        path.write_bytes(mark_image(path.read_bytes()))  # probdet's mark: a rerun may replace it
    finally:
        plt.close(fig)
