"""Interaction log directories (FORMATS.md): ``RUN/`` with ``interaction.yaml``, ``events.csv`` and optional truth.

Each file's reader sits with its format: :mod:`probdet.io.interaction_meta`, :mod:`probdet.io.events_file`,
:mod:`probdet.io.interaction_truth`; ``partners.csv`` is :mod:`probdet.io.partners_file`, sensor-model files
:mod:`probdet.io.sensor_file`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from probdet.errors import InputError
from probdet.io.atomic import atomic_write_text, building_dir
from probdet.io.events_file import read_events
from probdet.io.interaction_meta import FORMAT, InteractionMeta, read_meta, step_times
from probdet.io.interaction_truth import Labels, People, read_labels, read_people
from probdet.io.output_dirs import MARKER
from probdet.io.tables import bearing_deg_text, format_float, write_csv_rows
from probdet.io.yamlio import dump_yaml
from probdet.partner.model import FUNCTIONS, STIMULI, Events

__all__ = ["Interaction", "read_interaction", "write_interaction", "INTERACTION_WRITES"]

# every file probdet leaves in an interaction directory (a randomised log's scenario.yaml, an output marker): a
# previous directory holding anything else is never replaced (a user's file would go with it)
INTERACTION_WRITES = ("interaction.yaml", "events.csv", "people.csv", "labels.csv", "scenario.yaml", MARKER, ".*.part")


@dataclass(frozen=True, slots=True)
class Interaction:
    """A validated interaction directory."""

    root: Path
    meta: InteractionMeta
    events: Events
    people: People | None
    labels: Labels | None

    @property
    def steps_t(self) -> np.ndarray:
        """(K,) step times ``k * step_s`` [s] for ``k = 0, 1, ...`` while ``t <= duration_s``."""
        return step_times(self.meta.duration_s, self.meta.step_s)


def read_interaction(root: str | Path) -> Interaction:
    """Open and validate an interaction directory; every problem is one InputError line."""
    root = Path(root)
    if not root.is_dir():
        raise InputError(
            "not an interaction directory (does not exist)" if not root.exists() else "not a directory", source=root
        )
    meta = read_meta(root / "interaction.yaml")
    events = read_events(root / "events.csv")
    people = read_people(root / "people.csv") if (root / "people.csv").exists() else None
    labels = (
        read_labels(root / "labels.csv", duration_s=meta.duration_s, step_s=meta.step_s)
        if (root / "labels.csv").exists()
        else None
    )
    if labels is not None and people is not None:
        known = set(people.person_id.tolist())
        for i, pid in enumerate(labels.partner_id.tolist()):
            if pid and pid not in known:
                raise InputError(
                    f"partner {pid!r} is not in people.csv",
                    source=root / "labels.csv",
                    where=f"row {i + 2}, column 'partner_id'",
                )
    return Interaction(root=root, meta=meta, events=events, people=people, labels=labels)


def write_interaction(
    root: str | Path,
    meta: InteractionMeta,
    events: Events,
    *,
    people: People | None = None,
    labels: Labels | None = None,
) -> Path:
    """Write an interaction directory atomically (:func:`probdet.io.atomic.building_dir`).

    Built in a private folder beside ``ROOT`` and swapped in by renames; an existing ``ROOT`` is
    replaced only when it is empty or an interaction directory (holds
    ``interaction.yaml``) holding nothing but what probdet writes there (``INTERACTION_WRITES``): a user's
    file in it is refused before the build.
    """
    root = Path(root)
    with building_dir(root, own="interaction.yaml", writes=INTERACTION_WRITES) as tmp:
        tmp.mkdir()
        _write_files(tmp, meta, events, people, labels)
    return root


def _write_files(
    tmp: Path, meta: InteractionMeta, events: Events, people: People | None, labels: Labels | None
) -> None:
    doc: dict[str, Any] = {
        "format": FORMAT,
        "name": meta.name,
        "duration_s": float(meta.duration_s),
        "step_s": float(meta.step_s),
        **meta.cells.to_spec(),
    }
    atomic_write_text(tmp / "interaction.yaml", dump_yaml(doc))
    stim_name = {v: k for k, v in STIMULI.items()}
    write_csv_rows(
        tmp / "events.csv",
        ["t", "function", "bearing_deg", "range_m", "stimulus"],
        (
            [
                format_float(float(events.t[i])),
                FUNCTIONS[int(events.function[i])],
                bearing_deg_text(float(events.bearing_rad[i])),
                format_float(float(events.range_m[i])),
                stim_name.get(int(events.stimulus[i]), ""),
            ]
            for i in range(len(events))
        ),
    )
    if people is not None:
        write_csv_rows(
            tmp / "people.csv",
            ["t", "person_id", "bearing_deg", "range_m"],
            (
                [
                    format_float(float(people.t[i])),
                    people.person_id[i],
                    bearing_deg_text(float(people.bearing_rad[i])),
                    format_float(float(people.range_m[i])),
                ]
                for i in range(len(people.t))
            ),
        )
    if labels is not None:
        write_csv_rows(
            tmp / "labels.csv",
            ["t", "labeler", "partner_id"],
            ([format_float(float(labels.t[i])), labels.labeler[i], labels.partner_id[i]] for i in range(len(labels.t))),
        )
