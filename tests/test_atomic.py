"""Tests of the whole-or-nothing writer."""

from __future__ import annotations

import os
import stat

import pytest

from hephaestos import atomic
from hephaestos.atomic import write_atomic, write_together


def test_write_atomic_writes_text_and_bytes(tmp_path):
    write_atomic(tmp_path / "a.txt", "héllo\n")
    assert (tmp_path / "a.txt").read_text(encoding="utf-8") == "héllo\n"
    write_atomic(tmp_path / "b.bin", b"\x00\x01")
    assert (tmp_path / "b.bin").read_bytes() == b"\x00\x01"
    mode = stat.S_IMODE(os.stat(tmp_path / "b.bin").st_mode)
    assert mode == 0o666 & ~atomic._UMASK  # as a plain open() would create it


def test_write_atomic_replaces_an_existing_file(tmp_path):
    path = tmp_path / "a.txt"
    path.write_text("old")
    write_atomic(path, "new")
    assert path.read_text() == "new"
    assert os.listdir(tmp_path) == ["a.txt"]


def test_failure_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    path = tmp_path / "a.txt"
    path.write_text("old")

    def fail(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(atomic.os, "replace", fail)
    with pytest.raises(OSError, match="No space left"):
        write_atomic(path, "new")
    assert path.read_text() == "old"
    assert os.listdir(tmp_path) == ["a.txt"]


def test_missing_folder_and_bad_data_name_the_destination(tmp_path):
    with pytest.raises(OSError, match=r"cannot write .*nowhere.*a\.txt"):
        write_atomic(tmp_path / "nowhere" / "a.txt", "x")
    with pytest.raises(TypeError, match=r"a\.txt.*must be bytes or str, not int"):
        write_atomic(tmp_path / "a.txt", 5)
    assert os.listdir(tmp_path) == []


def test_files_written_together_appear_together_or_not_at_all(tmp_path):
    (tmp_path / "b.txt").write_text("old b")
    with pytest.raises(RuntimeError, match="the overlay failed"):
        with write_together():
            write_atomic(tmp_path / "a.txt", "new a")
            write_atomic(tmp_path / "b.txt", "new b")
            assert not (tmp_path / "a.txt").exists()  # staged, not yet in place
            raise RuntimeError("the overlay failed")
    assert sorted(os.listdir(tmp_path)) == ["b.txt"] and (tmp_path / "b.txt").read_text() == "old b"
    with write_together():
        write_atomic(tmp_path / "a.txt", "new a")
        with write_together():  # an inner block joins the outer one
            write_atomic(tmp_path / "b.txt", "new b")
        assert (tmp_path / "b.txt").read_text() == "old b"
    assert (tmp_path / "a.txt").read_text() == "new a" and (tmp_path / "b.txt").read_text() == "new b"
    assert sorted(os.listdir(tmp_path)) == ["a.txt", "b.txt"]


def test_a_terminated_command_leaves_no_temporary_file(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    script = (
        "import sys, time\n"
        "from hephaestos.app.options import handle_termination\n"
        "from hephaestos.atomic import write_atomic, write_together\n"
        "handle_termination()\n"
        "with write_together():\n"
        "    write_atomic(sys.argv[1], 'result')\n"
        "    print('staged', flush=True)\n"
        "    time.sleep(60)  # the overlay of a big image being drawn\n"
    )
    out = tmp_path / "result.json"
    process = subprocess.Popen([sys.executable, "-c", script, str(out)], stdout=subprocess.PIPE, text=True)
    assert process.stdout.readline() == "staged\n"
    assert len(list(tmp_path.glob(".result.json.*.tmp"))) == 1
    time.sleep(0.1)
    process.send_signal(signal.SIGTERM)
    assert process.wait(timeout=30) == 128 + signal.SIGTERM
    assert list(tmp_path.iterdir()) == []
