"""Tests of morphq.workers with real signals: a study's pool workers die with the study.

A ``morphq study --jobs 2`` runs in a subprocess; once its workers exist, the study is sent
SIGTERM (exit 143, a resume line, the workers gone) or SIGKILL (the workers killed by the
kernel through PR_SET_PDEATHSIG, or by their parent watchdog within a second).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from morphq.experiment.pool import process_pool

SRC = str(Path(__file__).resolve().parents[2] / "src")
TOML = (
    'name = "w"\n[grid]\nnodes = [30, 30]\n[multiresolution]\nlevels = 2\n'
    "[learning]\nepisodes = 100\nmax_steps = 40\n[stopping]\npause_every = 20\n"
    "rollouts = 50\n[aero]\npanels = 40\n"
)


def _children(pid: int) -> set[int]:
    """Process ids whose parent is ``pid`` (from /proc)."""
    out = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            ppid = int(stat.rsplit(")", 1)[1].split()[1])
            if ppid == pid:
                out.add(int(entry.name))
    return out


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def _start_study(tmp_path: Path) -> tuple[subprocess.Popen[str], set[int]]:
    (tmp_path / "w.toml").write_text(TOML)
    argv = [sys.executable, "-m", "morphq", "study", "--config", "w.toml", "--seeds", "0-7",
            "--jobs", "2", "--out", "S", "--quiet"]  # fmt: skip
    proc = subprocess.Popen(
        argv, cwd=tmp_path, env={**os.environ, "PYTHONPATH": SRC}, stderr=subprocess.PIPE,
        text=True,
    )  # fmt: skip
    deadline = time.monotonic() + 120
    workers: set[int] = set()
    while time.monotonic() < deadline and proc.poll() is None:
        # the pool's workers (and the spawn context's resource tracker)
        workers = _children(proc.pid)
        if len(workers) >= 3:
            break
        time.sleep(0.2)
    assert proc.poll() is None and len(workers) >= 2, "the study did not start its workers"
    time.sleep(1.0)  # let them import and start a run
    return proc, _children(proc.pid)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["SIGTERM", "SIGKILL"])
def test_study_workers_end_with_the_study(tmp_path: Path, sig: signal.Signals) -> None:
    proc, workers = _start_study(tmp_path)
    proc.send_signal(sig)
    rc = proc.wait(60)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and any(_alive(w) for w in workers):
        time.sleep(0.1)
    alive = [w for w in workers if _alive(w)]
    for w in alive:  # clean up before failing
        os.kill(w, signal.SIGKILL)
    assert not alive, f"workers {alive} outlived the study ({sig.name})"
    err = proc.stderr.read() if proc.stderr else ""
    if sig == signal.SIGTERM:
        assert rc == 143, err
        assert "morphq study: terminated;" in err and "Traceback" not in err
    else:
        assert rc == -signal.SIGKILL
    # the resource tracker removes the killed pool's semaphores without a warning (issue 17)
    assert "leaked semaphore" not in err, err
    # no run directory is left half-written: each is complete or holds no run file
    # (a write cut short leaves at most write_run's hidden staging folder, which is no run file)
    from morphq.experiment.store.write import STAGING_NAME

    for seed_dir in (tmp_path / "S").glob("seed*"):
        names = {p.name for p in seed_dir.iterdir()}
        assert "summary.json" in names or not (names - {".morphq.lock", STAGING_NAME}), names


def test_process_pool_kills_its_workers_on_an_exception() -> None:
    with pytest.raises(RuntimeError), process_pool(2) as pool:
        pool.submit(time.sleep, 30)
        procs = list(pool._processes.values())  # type: ignore[attr-defined]
        time.sleep(0.5)
        raise RuntimeError("stop")
    for p in procs:
        p.join(5)
        assert not p.is_alive()  # killed, not waited for (the task sleeps 30 s)


def test_process_pool_workers_ignore_sigint() -> None:
    with process_pool(1) as pool:
        handler = pool.submit(signal.getsignal, signal.SIGINT).result(60)
    assert handler == signal.SIG_IGN
