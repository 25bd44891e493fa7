"""Ctrl-C at any moment: exit 130, the previous outputs kept, no partial file, even when a ctypes
callback swallowed the KeyboardInterrupt; and a path that cannot be written is refused before work."""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import shutil
import signal
import sys
import tempfile

import pytest

from probdet.io import interrupt

from .conftest import refused, run_cli, tree_digest


def _swallowed_sigint() -> None:
    """Deliver SIGINT inside a ctypes callback, where the KeyboardInterrupt is printed and dropped."""
    libc = ctypes.CDLL(ctypes.util.find_library("c"))
    cmp_t = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.POINTER(ctypes.c_int), ctypes.POINTER(ctypes.c_int))

    sent = []

    def cmp(a, b):
        if not sent:
            sent.append(1)
            os.kill(os.getpid(), signal.SIGINT)  # the handler raises here, inside the callback
        return a[0] - b[0]

    arr = (ctypes.c_int * 3)(3, 1, 2)
    libc.qsort(arr, 3, ctypes.sizeof(ctypes.c_int), cmp_t(cmp))


def test_a_swallowed_interrupt_still_exits_130_and_writes_nothing(box, capsys, monkeypatch):
    b = box("seq")
    out = b / "det.csv"
    assert run_cli(capsys, ["detect", b / "seq", "--output", out, "--progress", "off"])[0] == 0
    previous = out.read_bytes()
    import probdet.commands.detect as detect

    real = detect.run_sequence
    swallowed = []
    monkeypatch.setattr(sys, "unraisablehook", lambda u: swallowed.append(u.exc_type))

    def compiling_then_running(*args, **kwargs):
        _swallowed_sigint()  # as numba's compiler callbacks do on a Ctrl-C during the first second
        return real(*args, **kwargs)

    monkeypatch.setattr(detect, "run_sequence", compiling_then_running)
    code, err = run_cli(capsys, ["detect", b / "seq", "--output", out, "--overlay", b / "ov", "--progress", "off"])
    assert swallowed and set(swallowed) == {KeyboardInterrupt}  # the callback really dropped it
    assert code == 130 and "interrupted" in err
    assert out.read_bytes() == previous and not (b / "ov").exists()
    assert sorted(p.name for p in b.iterdir()) == ["det.csv", "seq"]


def test_interrupt_deferred_during_a_commit_is_raised_after_it():
    with interrupt.handling():
        with pytest.raises(KeyboardInterrupt):
            with interrupt.deferred():
                os.kill(os.getpid(), signal.SIGINT)
                done = True  # reached: the handler only recorded the interrupt
        assert done and interrupt.interrupted()
    assert not interrupt.interrupted()  # the flag lives only while the handler is installed


_PATCHED = ((os, "replace"), (os, "rename"), (tempfile, "mkstemp"), (tempfile, "mkdtemp"))


def _count_calls(monkeypatch, on_call) -> None:
    """Patch the calls that create or move results; ``on_call(name)`` runs before each real one."""
    for mod, name in _PATCHED:
        real = getattr(mod, name)

        def patched(*a, _real=real, _name=name, **k):
            on_call(_name)
            return _real(*a, **k)

        monkeypatch.setattr(mod, name, patched)


_RUNS = {
    "simulate": lambda b: ["simulate", "p2", "--duration", "0.1", "--output", b / "seq"],
    "detect": lambda b: ["detect", b / "seq", "--output", b / "det.csv", "--overlay", b / "ov", "--progress", "off"],
}


@pytest.mark.parametrize("command", sorted(_RUNS))
def test_ctrl_c_at_every_write_keeps_the_previous_result_or_the_whole_new_one(box, capsys, monkeypatch, command):
    """SIGINT delivered just before the k-th file creation or rename of a run, for every k in turn."""
    b = box()
    assert run_cli(capsys, ["simulate", "p2", "--duration", "0.1", "--output", b / "short"])[0] == 0
    assert (
        run_cli(capsys, ["detect", b / "short", "--output", b / "det.csv", "--overlay", b / "ov", "--progress", "off"])[
            0
        ]
        == 0
    )
    assert run_cli(capsys, ["simulate", "p2", "--duration", "0.15", "--output", b / "seq"])[0] == 0
    saved = tree_digest(b)
    snapshot = b.parent / f"{b.name}.saved"
    shutil.copytree(b, snapshot, symlinks=True)
    argv = _RUNS[command](b)
    calls: list[str] = []
    with monkeypatch.context() as m:
        _count_calls(m, calls.append)
        assert run_cli(capsys, argv)[0] == 0
    new = tree_digest(b)
    assert new != saved and len(calls) > 5
    for k in range(len(calls)):
        shutil.rmtree(b)
        shutil.copytree(snapshot, b, symlinks=True)
        seen: list[str] = []

        def on_call(name, _k=k, _seen=seen):
            _seen.append(name)
            if len(_seen) == _k + 1:
                assert interrupt.active()
                os.kill(os.getpid(), signal.SIGINT)

        with monkeypatch.context() as m:
            _count_calls(m, on_call)
            code, err = run_cli(capsys, argv)
        assert code == 130, (k, calls[k], err)
        after = tree_digest(b)
        assert after in (saved, new), (k, calls[k], sorted(set(after.items()) ^ set(saved.items()))[:4])
        assert sorted(p.name for p in b.iterdir()) == sorted(p.name for p in snapshot.iterdir()), (k, calls[k])


def test_an_unwritable_output_is_refused_before_any_work(box, capsys, monkeypatch, tmp_path):
    import probdet.commands.detect as detect

    b = box("seq")
    monkeypatch.setattr(detect, "run_sequence", lambda *a, **k: pytest.fail("ran before the output was checked"))
    (b / "plain").write_text("a file")
    refused(capsys, ["detect", b / "seq", "--output", b / "plain" / "det.csv"], "is not a folder")
    if os.geteuid() != 0:
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o555)
        refused(capsys, ["detect", b / "seq", "--output", ro / "det.csv"], "not writable")
    try:
        fd = os.open("/sys/.probdet-probe", os.O_CREAT | os.O_WRONLY)
        os.close(fd)
        os.unlink("/sys/.probdet-probe")
    except OSError:  # a folder nobody can write in, whatever os.access says for root
        refused(capsys, ["detect", b / "seq", "--output", "/sys/probdet/det.csv"], "cannot write here")
