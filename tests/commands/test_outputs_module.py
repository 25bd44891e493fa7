"""probdet.io.outputs on its own: the staged commit, the marker, symlinks."""

from __future__ import annotations

import json

import pytest

from probdet.errors import InputError
from probdet.io.outputs import MARKER, check_dir, check_file, csv_header, staged_dir


def _write(work, files):
    for name, text in files.items():
        (work / name).parent.mkdir(parents=True, exist_ok=True)
        (work / name).write_text(text)


def test_commit_replaces_only_the_files_its_marker_lists(tmp_path):
    out = tmp_path / "out"
    with staged_dir(out, owner="t") as work:
        _write(work, {"a.txt": "1", "sub/b.txt": "2", "sub/c.txt": "3"})
    assert json.loads((out / MARKER).read_text())["files"] == ["a.txt", "sub/b.txt", "sub/c.txt"]
    (out / "sub" / "user.txt").write_text("the user's")
    with staged_dir(out, owner="t") as work:
        _write(work, {"a.txt": "new"})
    assert (out / "a.txt").read_text() == "new" and not (out / "sub" / "b.txt").exists()
    assert (out / "sub" / "user.txt").read_text() == "the user's"  # and so sub/ stays
    with pytest.raises(InputError, match="not written by probdet u"):
        with staged_dir(out, owner="u") as work:
            _write(work, {"x.txt": "x"})
    with pytest.raises(InputError, match="holds sub/user.txt, which probdet t did not write"):
        with staged_dir(out, owner="t") as work:
            _write(work, {"sub/user.txt": "x"})
    assert (out / "sub" / "user.txt").read_text() == "the user's"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_a_failed_build_leaves_the_previous_result(tmp_path):
    out = tmp_path / "out"
    with staged_dir(out, owner="t") as work:
        _write(work, {"a.txt": "1"})
    with pytest.raises(RuntimeError):
        with staged_dir(out, owner="t") as work:
            _write(work, {"a.txt": "2"})
            raise RuntimeError("half-way")
    assert (out / "a.txt").read_text() == "1" and sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_a_marker_never_makes_a_file_outside_the_folder_its_own(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (tmp_path / "precious.txt").write_text("keep")
    (out / MARKER).write_text(
        json.dumps(
            {
                "format": "probdet-output/1",
                "command": "t",
                "complete": True,
                "files": ["../precious.txt", str(tmp_path / "precious.txt")],
            }
        )
    )
    with staged_dir(out, owner="t") as work:
        _write(work, {"a.txt": "1"})
    assert (tmp_path / "precious.txt").read_text() == "keep"


def test_symlinks_to_inputs_are_seen_through(tmp_path):
    seq = tmp_path / "seq"
    seq.mkdir()
    (seq / "odometry.csv").write_text("frame,t,x,y,theta\n")
    (tmp_path / "link").symlink_to(seq)
    (tmp_path / "det.csv").symlink_to(seq / "odometry.csv")
    with pytest.raises(InputError, match="lies inside the input"):
        check_file(tmp_path / "link" / "odometry.csv", inputs=[seq.resolve()], signature=csv_header("frame"))
    with pytest.raises(InputError, match="lies inside the input"):
        check_file(tmp_path / "det.csv", inputs=[seq.resolve()], signature=csv_header("frame"))
    with pytest.raises(InputError, match="is an input"):
        check_dir(tmp_path / "link", owner="t", inputs=[seq.resolve()])


def test_an_empty_file_is_replaced_and_a_foreign_one_is_not(tmp_path):
    def header(head: bytes) -> bool:
        return head.startswith(b"frame,t,")

    empty = tmp_path / "det.csv"
    empty.touch()  # what mktemp leaves: nothing to lose
    assert check_file(empty, signature=header) == empty.resolve()
    foreign = tmp_path / "notes.csv"
    foreign.write_text("my notes\n")
    with pytest.raises(InputError, match="not a result written by probdet"):
        check_file(foreign, signature=header)
    previous = tmp_path / "old.csv"
    previous.write_text("frame,t,bearing_deg\n")
    assert check_file(previous, signature=header) == previous.resolve()
