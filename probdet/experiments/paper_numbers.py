"""The paper's published numbers, in one place, keyed by (scenario, method) of the built-in suite.

Table 2 (Section 4.3) compares three methods on one sequence where the robot and another robot
pass each other: our ``table2_pass_robot`` scenario. The paper's "Ours" is our ``paper`` method,
"Simple" is ``simple`` and "Previous" (reference [26]) is ``previous``. Table 3 (Section 4.4) gives
the paper's method on the five patterns ``p1`` .. ``p5``. Section 4.2.2 gives E1 and E2 of the
friendliness space map (our partner method ``paper``) on one interaction session, which
``interaction_default`` stands for. The counts are the paper's ``(N_C/N_A)`` and ``(N_C/N_O)``.

The values are kept as printed. Table 3's printed precisions of patterns 2, 3 and 4 (0.64, 0.64,
0.59) do not match its own printed counts (42/67 = 0.63, 17/29 = 0.59, 42/74 = 0.57), and its
F values are not always 2RP / (R + P) of its R and P (pattern 1: 0.78, printed 0.79).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Published", "PUBLISHED", "published"]


@dataclass(frozen=True, slots=True)
class Published:
    """One published result: the ratios (and counts where the paper prints them), and its source."""

    values: dict[str, float]  # metric name (R, P, F, E1, E2) -> value
    counts: dict[str, tuple[int, int]]  # metric name -> (numerator, denominator) as printed
    source: str  # where in the paper


def _table(R: float, P: float, F: float, nR: tuple[int, int], nP: tuple[int, int], source: str) -> Published:
    return Published(values={"R": R, "P": P, "F": F}, counts={"R": nR, "P": nP}, source=source)


# (task, scenario name, method name) -> published numbers
PUBLISHED: dict[tuple[str, str, str], Published] = {
    ("detection", "table2_pass_robot", "previous"): _table(0.18, 0.25, 0.21, (3, 17), (3, 12), "Table 2"),
    ("detection", "table2_pass_robot", "simple"): _table(0.63, 0.13, 0.21, (10, 16), (10, 79), "Table 2"),
    ("detection", "table2_pass_robot", "paper"): _table(0.94, 0.77, 0.85, (17, 18), (17, 22), "Table 2"),
    # the same Table 2 beside the pass-by under the paper's conditions (issue 20)
    ("detection", "table2_paper_conditions", "previous"): _table(0.18, 0.25, 0.21, (3, 17), (3, 12), "Table 2"),
    ("detection", "table2_paper_conditions", "simple"): _table(0.63, 0.13, 0.21, (10, 16), (10, 79), "Table 2"),
    ("detection", "table2_paper_conditions", "paper"): _table(0.94, 0.77, 0.85, (17, 18), (17, 22), "Table 2"),
    ("detection", "p1", "paper"): _table(1.00, 0.64, 0.79, (21, 21), (21, 33), "Table 3, pattern 1"),
    ("detection", "p2", "paper"): _table(0.98, 0.64, 0.77, (42, 43), (42, 67), "Table 3, pattern 2"),
    ("detection", "p3", "paper"): _table(0.80, 0.64, 0.71, (16, 20), (17, 29), "Table 3, pattern 3"),
    ("detection", "p4", "paper"): _table(0.93, 0.59, 0.72, (42, 45), (42, 74), "Table 3, pattern 4"),
    ("detection", "p5", "paper"): _table(0.93, 0.57, 0.71, (13, 14), (13, 23), "Table 3, pattern 5"),
    ("partner", "interaction_default", "paper"): Published(
        values={"E1": 0.95, "E2": 0.87}, counts={}, source="Section 4.2.2"
    ),
}


def published(task: str, scenario: str | None, method: str) -> Published | None:
    """The paper's numbers for built-in ``scenario`` run with ``method``, or None where it has none.

    ``scenario`` is the built-in scenario's name (None for a directory on disk, which has none).

    Examples
    --------
    >>> published("detection", "table2_pass_robot", "paper").values["F"]
    0.85
    >>> published("detection", "p1", "probabilistic") is None
    True
    """
    if scenario is None:
        return None
    return PUBLISHED.get((task, scenario, method))
