"""The randomised scene's surface and sensor effects: glossy floors, cast shadows, motion blur, wide mirrors.

They are drawn from a random stream of their own (``random-effects``), after and apart from every
other factor, so that adding them left the rest of each seed's draw (camera, room, route, objects,
movers, odometry, light) as it was. The ranges are the ``room`` and ``light`` keys of
:mod:`probdet.sim.random_ranges` (docs/simulator.md).
"""

from __future__ import annotations

import zlib
from typing import Any

import numpy as np

from probdet.sim.random_elements import _r, _u

__all__ = ["draw_effects"]


def draw_effects(seed: int, R: dict[str, dict[str, Any]], room: dict[str, Any]) -> dict[str, Any]:
    """The effects of ``seed``'s scene: ``gloss`` (None or lamps, strength, spread),
    ``cast_shadow_strength`` [1], ``exposure_ms`` [ms] (0: none) and ``wide_fraction`` (None, or the rim of a wide
    mirror as a fraction of its horizon radius; drawn last, so the others are as they were before it).

    Parameters
    ----------
    seed : int
        The scene's seed.
    R : dict
        The merged factor ranges (:func:`probdet.sim.random_ranges.merged_ranges`).
    room : dict
        The room of the draw (its walls and height place the lamps).
    """
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), zlib.crc32(b"random-effects")]))
    rr, rl = R["room"], R["light"]
    gloss = None
    if rng.random() < rr["p_glossy"]:
        n = int(rng.integers(int(rr["lamps"][0]), int(rr["lamps"][1]) + 1))
        z = room["wall_height_m"] - 0.05
        lamps = [
            [
                _r(rng.uniform(room["x0"] + 0.3, room["x1"] - 0.3), 3),
                _r(rng.uniform(room["y0"] + 0.3, room["y1"] - 0.3), 3),
                _r(z, 3),
            ]
            for _ in range(n)
        ]
        gloss = {
            "lamps_m": lamps,
            "strength": _r(_u(rng, rr["gloss_strength"]), 1),
            "spread_rad": _r(_u(rng, rr["gloss_spread_rad"]), 3),
        }
    shadows = _r(_u(rng, rl["shadow_strength"]), 3) if rng.random() < rl["p_cast_shadows"] else 0.0
    exposure = _r(_u(rng, rl["exposure_ms"]), 2) if rng.random() < rl["p_motion_blur"] else 0.0
    rc = R["camera"]
    wide = _r(_u(rng, rc["wide_fraction"]), 3) if rng.random() < rc["p_wide"] else None
    return {"gloss": gloss, "cast_shadow_strength": shadows, "exposure_ms": exposure, "wide_fraction": wide}
