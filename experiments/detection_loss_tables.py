"""The Markdown tables of experiments/detection_losses.py: misses by cause, false detections by class
and robot motion, and both against the scene factors (turn rate, range, glossy floor, cast shadows)."""

from __future__ import annotations

from collections import Counter

import numpy as np

MISS_GROUPS = (("hidden", "hidden"), ("beyond 1st", "seen, beyond"), ("no ray", "seen, but"),
               ("segmentation", "segmentation"), ("tracking", "tracking"), ("static", "on the person"),
               ("grouping", "moving"))  # fmt: skip
FALSE_GROUPS = (("mover", ("on a mover", "beside a mover")), ("junction", ("occlusion",)),
                ("base/wall at", ("static base", "wall base")), ("above floor", ("above the floor",)),
                ("floor", ("floor",)))  # fmt: skip
FACTORS = (
    ("turn rate [rad/s]", "turn", (0.0, 0.3, 0.7, np.inf)),
    ("range [m]", "range", (0.0, 1.5, 2.5, 3.5, 5.0, np.inf)),
    ("glossy floor", "glossy_floor", (0, 1, 2)),
    ("cast shadows", "cast_shadows", (0.0, 1e-9, 0.5, np.inf)),
)


def _pct(n: int, d: int) -> str:
    return f"{n / d:.2f}" if d else "-"


def _f(n_a: int, n_o: int, n_c: int) -> str:
    return f"{2 * n_c / (n_a + n_o):.2f}" if n_a + n_o else "-"


def _bin_name(edges, i: int) -> str:
    lo, hi = edges[i], edges[i + 1]
    if edges == (0, 1, 2):
        return ("no", "yes")[i]
    if hi == 1e-9:
        return "0"
    return f">= {lo:g}" if not np.isfinite(hi) else f"{lo:g}-{hi:g}"


def print_tables(total: dict, seeds: list[int], a) -> None:
    """The Markdown tables: misses by cause, false detections by class and robot motion, both by factor."""
    pairs, falses = total["pairs"], total["false"]
    n_a, n_o, n_c = (int(v) for v in total["N"])
    misses = Counter(p["cause"] for p in pairs if p["cause"] != "hit")
    n_miss = n_a - n_c
    print(f"Seeds {seeds[0]}-{seeds[-1]} ({len(seeds)}): N_A {n_a}, N_O {n_o}, N_C {n_c}; "
          f"R {_pct(n_c, n_a)}, P {_pct(n_c, n_o)} (the experiment's counts, checked per seed).\n")  # fmt: skip
    print(f"Misses by cause ({n_miss}); `F if found`: the pooled F were these misses found (each a correct detection):")
    print("\n| cause | misses | share of misses | share of N_A | F if found |\n|---|---|---|---|---|")
    for cause, n in sorted(misses.items(), key=lambda kv: -kv[1]):
        print(f"| {cause} | {n} | {_pct(n, n_miss)} | {_pct(n, n_a)} | {_f(n_a, n_o + n, n_c + n)} |")
    print(f"| all | {n_miss} | 1.00 | {_pct(n_miss, n_a)} | {_f(n_a, n_o + n_miss, n_a)} |")
    hidden = sum(n for c, n in misses.items() if c.startswith("hidden"))
    beyond = misses["seen, beyond a nearer boundary (over a low object)"]
    print(f"\nUpper bound on R for any detector of floor contacts: 1 - hidden / N_A = {_pct(n_a - hidden, n_a)}; "
          f"for one that reads only the first boundary on each ray: {_pct(n_a - hidden - beyond, n_a)}.\n")  # fmt: skip
    st = [p for p in pairs if p["cause"].startswith("on the person")]
    if st:
        print("Misses classified static, by range and the person's speed over the floor; `radial`: the median share")
        print("of that speed along the line of sight; `relative`: the median speed relative to the robot [m/s]:\n")
        sp = (0.0, 0.5, 1.0, 2.0, np.inf)
        rg = FACTORS[1][2]
        print(
            "| range [m] | "
            + " | ".join(f"{_bin_name(sp, i)} m/s" for i in range(len(sp) - 1))
            + " | radial | relative |"
        )
        print("|---" * (len(sp) + 2) + "|")
        for i in range(len(rg) - 1):
            sel = [p for p in st if rg[i] <= p["range"] < rg[i + 1]]
            if not sel:
                continue
            cnt = [sum(sp[j] <= p["speed"] < sp[j + 1] for p in sel) for j in range(len(sp) - 1)]
            rad = np.median([p["radial_speed"] / max(p["speed"], 1e-6) for p in sel])
            rel = np.median([p["rel_speed"] for p in sel])
            print(f"| {_bin_name(rg, i)} | " + " | ".join(str(c) for c in cnt) + f" | {rad:.2f} | {rel:.2f} |")
        print()
    fc = Counter(f["cls"] for f in falses if f["cls"] != "matched")
    n_false = n_o - n_c
    pts = total["points"]
    n_pts = sum(v for c, v in pts.items() if not c.startswith("window: "))
    print(f"False detections by class ({n_false}) and robot motion; `tracked` is the class's share of all tracked")
    print("points in the frames with a false detection (what a class would hold by chance); `window` the share of")
    print("the class's detections (and of its tracked points) with a true boundary jump in the tracking window;")
    print("`F if gone`: the pooled F without the class's false detections.\n")
    print("| class | false | share | F if gone | tracked | window | turning | driving | stopped |")
    print("|---|---|---|---|---|---|---|---|---|")
    for cls in sorted(set(fc) | {c for c in pts if not c.startswith("window: ")}, key=lambda c: (-fc[c], -pts[c])):
        sel = [f for f in falses if f["cls"] == cls]
        by = Counter(f["motion"] for f in sel)
        n = fc[cls]
        win = f"{_pct(sum(f['window'] for f in sel), n)} ({_pct(pts['window: ' + cls], pts[cls])})"
        print(f"| {cls} | {n} | {_pct(n, n_false)} | {_f(n_a, n_o - n, n_c)} | {_pct(pts[cls], n_pts)} | {win} "
              f"| {by['turning']} | {by['driving']} | {by['stopped']} |")  # fmt: skip
    sel = [f for f in falses if f["cls"] != "matched"]
    by = Counter(f["motion"] for f in sel)
    n_win = sum(v for c, v in pts.items() if c.startswith("window: "))
    win = f"{_pct(sum(f['window'] for f in sel), n_false)} ({_pct(n_win, n_pts)})"
    print(f"| all | {n_false} | 1.00 | {_f(n_a, n_c, n_c)} | 1.00 | {win} | {by['turning']} | {by['driving']} "
          f"| {by['stopped']} |\n")  # fmt: skip
    mg = " | ".join(g for g, _ in MISS_GROUPS)
    fg = " | ".join(g for g, _ in FALSE_GROUPS)
    for name, key, edges in FACTORS:
        print(f"By {name} (misses and false detections per group; R and P of the bin):\n")
        print(
            f"| {name} | N_A | R | {mg} | N_O | P | {fg} |\n"
            + "|---" * (7 + len(MISS_GROUPS) + len(FALSE_GROUPS))
            + "|"
        )
        for i in range(len(edges) - 1):
            ps = [p for p in pairs if edges[i] <= p[key] < edges[i + 1]]
            fs = [f for f in falses if edges[i] <= f[key] < edges[i + 1]]
            if not ps and not fs:
                continue
            hits = sum(p["cause"] == "hit" for p in ps)
            tp = sum(f["cls"] == "matched" for f in fs)
            mcol = [sum(p["cause"].startswith(pre) for p in ps) for _, pre in MISS_GROUPS]
            fcol = [sum(f["cls"].startswith(pre) for f in fs) for _, pre in FALSE_GROUPS]
            print(f"| {_bin_name(edges, i)} | {len(ps)} | {_pct(hits, len(ps))} | " + " | ".join(map(str, mcol))
                  + f" | {len(fs)} | {_pct(tp, len(fs))} | " + " | ".join(map(str, fcol)) + " |")  # fmt: skip
        print()
