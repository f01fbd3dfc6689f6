"""Tests of morphq.runlock: output paths checked first, run directories owned by one process.

The locks are tested across real processes (a holder in a subprocess, killed with SIGKILL to
check that no stale lock survives it) and with two ``morphq learn`` racing into one --out.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from morphq._output import check_out_path
from morphq.experiment.store.lock import LOCK_NAME, DirectoryBusyError, claim

SRC = str(Path(__file__).resolve().parents[2] / "src")


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": SRC}


def test_check_out_path_refuses_what_cannot_be_a_directory(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("x")
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    cases = {
        tmp_path / "file" / "run": "is a file, so",
        tmp_path / "file": "exists and is not a directory",
        tmp_path / ("n" * 256): "is 256 bytes long; a file name is at most 255 bytes",
        tmp_path / "dangling": "dangling symbolic link",
        tmp_path / "dangling" / "run": "dangling symbolic link",
    }
    for path, message in cases.items():
        with pytest.raises(ValueError, match=message) as err:
            check_out_path(path)
        assert "\n" not in str(err.value) and str(err.value).startswith("--out: ")
    with pytest.raises(ValueError, match="empty"):
        check_out_path("")
    assert check_out_path(tmp_path / "a" / "b" / "new") == tmp_path / "a" / "b" / "new"
    assert not (tmp_path / "a").exists()  # checking creates nothing


def test_claim_is_exclusive_and_released(tmp_path: Path) -> None:
    d = tmp_path / "run"
    lock = claim(d)
    assert lock.created and (d / LOCK_NAME).read_text().strip() == str(os.getpid())
    with pytest.raises(
        DirectoryBusyError, match=rf"in use by another morphq run \(pid {os.getpid()}\)"
    ):
        claim(d)
    lock.release()
    assert not (d / LOCK_NAME).exists()
    with claim(d) as again:
        assert not again.created
    assert not (d / LOCK_NAME).exists()


def _holder(d: Path) -> subprocess.Popen[str]:
    code = (
        "import sys, time; from morphq.experiment.store.lock import claim; "
        f"lock = claim({str(d)!r}); print('held', flush=True); time.sleep(3600)"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code], stdout=subprocess.PIPE, text=True, env=_env()
    )
    assert proc.stdout is not None and proc.stdout.readline().strip() == "held"
    return proc


def test_a_lock_held_by_another_process_and_dropped_when_it_is_killed(tmp_path: Path) -> None:
    d = tmp_path / "run"
    proc = _holder(d)
    try:
        with pytest.raises(DirectoryBusyError, match=f"pid {proc.pid}"):
            claim(d)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    assert (d / LOCK_NAME).exists()  # the killed holder could not remove its file...
    with claim(d):  # ...but the kernel dropped its lock: no stale lock
        pass


def _tiny_learn(tmp_path: Path) -> list[str]:
    cfg = tmp_path / "tiny.toml"
    cfg.write_text(
        'name = "race"\n[grid]\nnodes = [30, 30]\n[multiresolution]\nlevels = 2\n'
        "[learning]\nepisodes = 100\nmax_steps = 40\n[stopping]\npause_every = 20\n"
        "rollouts = 50\n[aero]\npanels = 40\n"
    )
    return [sys.executable, "-m", "morphq", "learn", "--config", str(cfg), "--out", "r", "-q"]


def test_two_learn_runs_into_one_out_one_exits_2_at_once(tmp_path: Path) -> None:
    """Two runs race for one directory: one finishes, the other exits 2 with one line.

    No clock is read: on a loaded machine (or with the kernels compiling) the winner may take
    minutes. "At once" is the next test's, against a lock that is certainly held.
    """
    argv = _tiny_learn(tmp_path)
    procs = [
        subprocess.Popen(argv, cwd=tmp_path, env=_env(), stderr=subprocess.PIPE, text=True)
        for _ in range(2)
    ]
    results = [(p.wait(1800), p.stderr.read() if p.stderr else "") for p in procs]
    codes = sorted(rc for rc, _ in results)
    assert codes == [0, 2], results
    loser = next(err for rc, err in results if rc == 2)
    # the loser finds the directory locked, or (on a loaded machine, where the winner can
    # finish before the loser starts) holding the winner's finished run: one line either way
    assert loser.count("\n") == 1
    assert "is in use by another morphq run" in loser or "--force" in loser, loser
    assert (tmp_path / "r" / "summary.json").is_file()
    assert not (tmp_path / "r" / LOCK_NAME).exists()


def test_a_learn_run_into_a_held_out_exits_2_without_waiting_for_it(tmp_path: Path) -> None:
    """The lock's holder never lets go while the run is alive, so a run that waited for the
    lock would hang here (until the holder is killed): it must exit 2 while the holder holds."""
    holder = _holder(tmp_path / "r")
    try:
        proc = subprocess.run(
            _tiny_learn(tmp_path), cwd=tmp_path, env=_env(), capture_output=True, text=True,
            timeout=600, check=False,
        )  # fmt: skip
        assert holder.poll() is None  # still holding: the run did not outwait it
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait(10)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1
    assert f"is in use by another morphq run (pid {holder.pid})" in proc.stderr, proc.stderr
    assert not (tmp_path / "r" / "summary.json").exists()


def test_a_lock_that_cannot_be_written_leaves_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """On a full disk the lock file's pid could not be written: the claim failed with the
    lock file (and the directory it made) left behind."""
    import errno

    import morphq.experiment.store.lock as lock_module

    def full(fd: int, length: int) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(lock_module.os, "ftruncate", full)
    with pytest.raises(ValueError, match=r"--out: cannot lock .*: No space left on device"):
        claim(tmp_path / "run")
    assert list(tmp_path.iterdir()) == []
    (tmp_path / "kept").mkdir()
    with pytest.raises(ValueError, match="cannot lock"):
        claim(tmp_path / "kept")
    assert list((tmp_path / "kept").iterdir()) == []  # a directory it did not make is kept
