"""Ctrl-C at any moment: exit 130, the previous outputs kept, no partial file, even when a ctypes
callback swallowed the KeyboardInterrupt; and a path that cannot be written is refused before work."""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import signal
import sys
import threading
import time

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


def _interrupt_after(delay_s: float) -> threading.Thread:
    """A thread that sends SIGINT ``delay_s`` after the command line installed its handler."""
    def go():
        while not interrupt._STATE.active:
            time.sleep(0.001)
        end = time.monotonic() + delay_s
        while interrupt._STATE.active and time.monotonic() < end:
            time.sleep(0.001)
        if interrupt._STATE.active:
            os.kill(os.getpid(), signal.SIGINT)
    th = threading.Thread(target=go)
    th.start()
    return th


@pytest.mark.parametrize("delay_s", [0.0, 0.02, 0.3, 30.0])
def test_ctrl_c_at_any_moment_keeps_the_previous_result(box, capsys, delay_s, monkeypatch):
    b = box()
    seq = b / "seq"
    argv = ["simulate", "p2", "--duration", "0.2", "--output", seq]
    assert run_cli(capsys, argv)[0] == 0
    before = tree_digest(b)
    argv[3] = "0.3"  # a different result: 9 frames instead of 6
    previous = signal.signal(signal.SIGINT, lambda *a: None)  # a late signal must not stop pytest
    try:
        th = _interrupt_after(delay_s)
        code, err = run_cli(capsys, argv)
        th.join()
    finally:
        signal.signal(signal.SIGINT, previous)
    assert code in (0, 130), err
    after = tree_digest(b)
    if code == 130:
        assert after == before
    else:
        assert len([p for p in after if p.startswith("seq/frames/")]) == 9
    assert sorted(p.name for p in b.iterdir()) == ["seq"]  # no staging folder left behind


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
