"""One set of flags: -q/--quiet, --out, --force, --jobs mean the same on every command that has
them, and a usage error names the subcommand (issue 21)."""

from __future__ import annotations

import argparse

import pytest

from morphq.cli import COMMANDS, build_parser, main


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser(every=True)
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    raise AssertionError("no subcommands")


def _option(p: argparse.ArgumentParser, flag: str) -> argparse.Action | None:
    return next((a for a in p._actions if flag in a.option_strings), None)


@pytest.mark.parametrize("command", COMMANDS)
def test_the_shared_flags_mean_the_same_everywhere(command: str) -> None:
    p = _subparsers()[command]
    quiet = _option(p, "--quiet")
    if quiet is not None:
        assert quiet.option_strings == ["-q", "--quiet"] and quiet.dest == "quiet"
        assert quiet.nargs == 0 and quiet.default is False
    assert _option(p, "-q") is quiet
    out = _option(p, "--out")
    if out is not None:
        assert out.dest == "out" and out.default is None and out.metavar is not None
    force = _option(p, "--force")
    if force is not None:
        assert force.dest == "force" and force.nargs == 0 and force.default is False
    jobs = _option(p, "--jobs")
    if jobs is not None:
        assert jobs.dest == "jobs" and jobs.type is int and jobs.default in (1, None)


@pytest.mark.parametrize("command", ["study", "tune", "plot", "learn", "report", "fly"])
def test_every_command_with_progress_takes_q(command: str) -> None:
    assert _option(_subparsers()[command], "-q") is not None


@pytest.mark.parametrize("command", ["study", "tune", "plot", "learn"])
def test_an_unknown_flag_is_reported_by_its_command(
    command: str, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = [command, "--no-such-flag"] + (["somedir"] if command == "plot" else [])
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith(f"morphq {command}: error: unrecognized arguments: --no-such-flag")
    assert len(err.strip().splitlines()) == 1
