"""The shipped configurations give bit-identical results to the reference recorded before the
package was restructured into layers (issue 8; see ``tests/bit_reference.py``)."""

from __future__ import annotations

import json

import pytest

from bit_reference import CONFIGS, REFERENCE, SEEDS, run

_REFERENCE = json.loads(REFERENCE.read_text())

_CASES = [
    pytest.param(name, seed, marks=[pytest.mark.slow] if name == "paper" else [])
    for name in CONFIGS
    for seed in SEEDS
]


@pytest.mark.parametrize(("name", "seed"), _CASES)
def test_bit_identical_to_reference(name: str, seed: int) -> None:
    expected = _REFERENCE[f"{name}/{seed}"]
    got = run(name, seed)
    for exp_level, got_level in zip(expected["levels"], got["levels"], strict=True):
        assert got_level == exp_level, f"{name} seed {seed} level {exp_level['level']}"
    assert got == expected


def test_reference_covers_every_shipped_config() -> None:
    from morphq.experiment.config import shipped_configs

    assert set(shipped_configs()) == set(CONFIGS)
    assert set(_REFERENCE) == {f"{n}/{s}" for n in CONFIGS for s in SEEDS}
