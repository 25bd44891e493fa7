"""Which code made a result: the git revision of the source tree and a hash of the package source."""

from __future__ import annotations

import subprocess
from pathlib import Path

__all__ = ["code_revision", "code_hash"]


def code_revision() -> str | None:
    """The git commit of the source tree probdet runs from (``+dirty`` when modified), or None."""
    root = Path(__file__).resolve().parents[2]
    if not (root / ".git").exists():
        return None
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=5)
        if head.returncode != 0:
            return None
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no", "--", "probdet"],
            cwd=root,
            capture_output=True,
            text=True,
            timeout=5,
        )
        return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


def code_hash() -> str:
    """SHA-256 (first 16 hex digits) of the probdet package's source: which code made a result.

    Cells record it; reusing a result made by other code is allowed (the config decides what is
    rerun) but reported, since a changed detector gives changed numbers (``--fresh`` reruns).
    """
    import hashlib

    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root).as_posix()
        if rel.startswith("commands/") or (
            rel.startswith("experiments/") and rel not in ("experiments/worker.py", "experiments/simdata.py")
        ):
            continue  # command line, tables and plots: they do not change a cell's numbers
        h.update(rel.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]
