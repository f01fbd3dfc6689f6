"""Tiny real runs and studies shared by tests/plotting and tests/cli (a few seconds each)."""

from __future__ import annotations

from pathlib import Path

from morphq.cli import main

BASE = """\
[grid]
nodes = [40, 60]
[multiresolution]
levels = 2
[learning]
episodes = 200
[stopping]
pause_every = 50
rollouts = 100
[aero]
panels = 40
"""


def make_run(tmp: Path, name: str, extra: str = "", seed: int = 0) -> Path:
    """A finished two-level run directory of config ``extra`` + :data:`BASE`."""
    cfg = tmp / f"{name}.toml"
    cfg.write_text(f'name = "{name}"\n' + extra + BASE)
    out = tmp / name
    assert main(["learn", "--config", str(cfg), "--out", str(out), "--seed", str(seed), "-q"]) == 0
    return out


def make_study(tmp: Path, seeds: str = "0-2") -> Path:
    """A finished study directory of :data:`BASE` over ``seeds``."""
    cfg = tmp / "tiny.toml"
    cfg.write_text('name = "tiny"\n' + BASE)
    out = tmp / "study"
    assert (
        main(["study", "--config", str(cfg), "--seeds", seeds, "--out", str(out), "--quiet"]) == 0
    )
    return out
