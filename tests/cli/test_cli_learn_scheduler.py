"""``morphq learn --goals --scheduler ADDRESS``: a malformed or unreachable address is refused as
``morphq study --scheduler`` refuses it (the same line, exit 2), within 10 s, before any work
and with nothing written."""

from __future__ import annotations

import contextlib
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from morphq.cli import main

pytest.importorskip("distributed")


@contextlib.contextmanager
def _silent_peer() -> Iterator[str]:
    """A TCP server on 127.0.0.1 that accepts every connection and never says anything."""
    server = socket.create_server(("127.0.0.1", 0))
    held: list[socket.socket] = []

    def serve() -> None:
        with contextlib.suppress(OSError):
            while True:
                held.append(server.accept()[0])

    threading.Thread(target=serve, daemon=True).start()
    try:
        yield f"tcp://127.0.0.1:{server.getsockname()[1]}"
    finally:
        server.close()
        for conn in held:
            conn.close()


def _closed_port() -> str:
    with socket.create_server(("127.0.0.1", 0)) as s:
        port = s.getsockname()[1]  # free now, closed once the block ends
    return f"tcp://127.0.0.1:{port}"


def _refusal(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, float]:
    """(exit status, the one stderr line without its ``morphq CMD: error:`` prefix, seconds)."""
    t0 = time.perf_counter()
    code = main(argv)
    seconds = time.perf_counter() - t0
    out, err = capsys.readouterr()
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    prefix = f"morphq {argv[0]}: error: "
    assert lines[0].startswith(prefix), lines[0]
    return code, lines[0][len(prefix) :], seconds


@pytest.mark.parametrize(
    ("address", "message"),
    [
        ("localhost", "--scheduler takes an address such as tcp://host:8786, got 'localhost'"),
        (None, "--scheduler: no Dask scheduler answered at"),  # a closed port
    ],
)
def test_learn_goals_refuses_a_bad_scheduler_as_study_does(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], address: str | None, message: str
) -> None:
    address = address or _closed_port()
    learn = ["learn", "--goals", "0.3,0.4", "--scheduler", address, "--out", str(tmp_path / "l")]
    code, line, seconds = _refusal(learn, capsys)
    assert code == 2 and line.startswith(message) and seconds < 10.0
    assert not (tmp_path / "l").exists()
    study = ["study", "--seeds", "0", "--scheduler", address, "--out", str(tmp_path / "s")]
    assert _refusal(study, capsys)[:2] == (2, line)


def test_learn_goals_gives_up_on_a_silent_peer_within_10_s(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with _silent_peer() as address:
        argv = ["learn", "--goals", "0.3,0.4", "--scheduler", address]
        code, line, seconds = _refusal([*argv, "--out", str(tmp_path / "l")], capsys)
    assert code == 2 and seconds < 10.0
    assert line.startswith(f"--scheduler: no Dask scheduler answered at {address!r} within")
    assert not (tmp_path / "l").exists()


@pytest.mark.parametrize("address", ["localhost", None])
@pytest.mark.parametrize("existing", [False, True], ids=["new --out", "empty --out"])
def test_learn_at_incidences_probes_the_scheduler_before_claiming_the_directory(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], address: str | None, existing: bool
) -> None:
    """``--alpha A --alpha B --scheduler ADDRESS`` claimed --out (writing its record and
    config.toml), printed the first incidence's line, then probed the address: a bad address
    left an existing --out holding files, and two lines on stderr."""
    address = address or _closed_port()
    out = tmp_path / "l"
    if existing:
        out.mkdir()
    argv = ["learn", "--goals", "0.3,0.4", "--alpha", "0,2", "--scheduler", address]
    code, line, seconds = _refusal([*argv, "--out", str(out)], capsys)
    assert code == 2 and line.startswith("--scheduler") and seconds < 10.0
    assert (list(out.iterdir()) == []) if existing else not out.exists()


class _Client:
    """A stand-in for a Dask client: its executor is a thread pool."""

    closed = 0

    def get_executor(self) -> object:
        import concurrent.futures

        return concurrent.futures.ThreadPoolExecutor(1)

    def close(self, timeout: float = 0) -> None:
        type(self).closed += 1


def test_learn_at_incidences_connects_to_the_scheduler_once(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """The address was probed (and a client made) once per incidence."""
    import morphq.commands.scheduler
    from doubles import TINY_GOALS

    calls: list[str] = []
    monkeypatch.setattr(_Client, "closed", 0)

    def connect(address: str) -> _Client:
        calls.append(address)
        return _Client()

    monkeypatch.setattr(morphq.commands.scheduler, "connect_scheduler", connect)
    (tmp_path / "tiny.toml").write_text(TINY_GOALS)
    out = tmp_path / "c"
    argv = ["learn", "--config", str(tmp_path / "tiny.toml"), "--goals", "0.35", "--alpha", "0,2"]
    assert main([*argv, "--scheduler", "tcp://x:1", "--out", str(out), "-q"]) == 0
    assert calls == ["tcp://x:1"] and _Client.closed == 1
    assert (out / "alpha_0" / "summary.json").is_file() and (out / "alpha_2").is_dir()
