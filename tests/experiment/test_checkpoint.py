"""Tests of morphq.experiment.store.checkpoint: plain-data checkpoints, never unpickled, checked
whole.

The states come from a real small run (a linear stand-in for the aerodynamic model); each test
either resumes from a decoded state and compares with the uninterrupted run field by field, or
damages a checkpoint (bytes, JSON fields, arrays, re-signed so that only the validation can
catch it) and expects one CheckpointError line naming the file.
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
import os
import pickle
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from doubles import LinearAero
from morphq import __version__
from morphq.aero.model import make_model
from morphq.airfoil.problem import full_parameters, run_experiment
from morphq.experiment.config import load_config, with_overrides
from morphq.experiment.store.checkpoint import (
    CHECKPOINT_NAME,
    LEGACY_CHECKPOINT_NAME,
    CheckpointError,
    _digest,
    decode_checkpoint,
    encode_checkpoint,
    load_checkpoint,
    save_checkpoint,
)
from morphq.experiment.store.npz import ArchiveError, read_archive
from morphq.learn.records import NullObserver, PauseRecord, RunState


def tiny_config() -> Any:
    return with_overrides(
        load_config(),
        [
            "grid.nodes=[30, 40]",
            "multiresolution.levels=2",
            "learning.episodes=120",
            "learning.max_steps=40",
            "stopping.pause_every=20",
            "stopping.rollouts=50",
        ],
    )


class Recorder(NullObserver):
    def __init__(self) -> None:
        self.states: list[RunState] = []
        self.records: list[PauseRecord] = []

    def paused(self, state: RunState, record: PauseRecord) -> None:
        self.states.append(state)
        self.records.append(record)


@pytest.fixture(scope="module")
def reference() -> tuple[Any, Recorder]:
    rec = Recorder()
    result = run_experiment(
        tiny_config(), 5, observer=rec, aero=LinearAero(), end_to_end_trials=200
    )
    return result, rec


def encode(state: RunState, records: Any = ()) -> bytes:
    buf = io.BytesIO()
    encode_checkpoint(buf, state, state.config, state.seed, records=records, level_episodes={})
    return buf.getvalue()


def members(data: bytes) -> dict[str, np.ndarray]:
    with np.load(io.BytesIO(data), allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def repack(arrays: dict[str, np.ndarray], meta: dict[str, Any], sign: bool = True) -> bytes:
    """An archive of ``arrays`` and ``meta``, with a valid checksum when ``sign``."""
    meta = dict(meta)
    if sign:
        body = {k: v for k, v in meta.items() if k != "sha256"}
        meta["sha256"] = _digest(body, arrays)
    out = dict(arrays)
    out["meta.json"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    buf = io.BytesIO()
    np.savez(buf, **out)
    return buf.getvalue()


def split(data: bytes) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    m = members(data)
    meta = json.loads(m.pop("meta.json").tobytes())
    return m, meta


def same_result(a: Any, b: Any) -> None:
    """Every field of two ExperimentResults equal, wall times aside."""
    for la, lb in zip(a.levels, b.levels, strict=True):
        for f in dataclasses.fields(la):
            if f.name == "wall_time_s":
                continue
            va, vb = getattr(la, f.name), getattr(lb, f.name)
            if isinstance(va, np.ndarray):
                np.testing.assert_array_equal(va, vb, err_msg=f.name)
            elif isinstance(va, float) and math.isnan(va):
                assert math.isnan(vb), f.name
            else:
                assert va == vb, f.name
    for f in dataclasses.fields(a):
        if f.name in ("levels", "wall_time_s", "config"):
            continue
        va, vb = getattr(a, f.name), getattr(b, f.name)
        assert va == vb or (isinstance(va, float) and math.isnan(va) and math.isnan(vb)), f.name


def test_resume_from_every_pause_after_a_round_trip_is_identical(reference: Any) -> None:
    result, rec = reference
    for i, state in enumerate(rec.states):
        ck = decode_checkpoint(encode(state, rec.records[: i + 1]))
        assert ck.records == tuple(rec.records[: i + 1])
        resumed = run_experiment(
            result.config, 5, resume=ck.state, aero=LinearAero(), end_to_end_trials=200
        )
        same_result(result, resumed)


def test_aero_evaluations_do_not_depend_on_the_model_cache() -> None:
    """A resumed run starts with a cold cache; the count is that of the states of this run."""
    cfg = tiny_config()
    rec = Recorder()
    fresh = run_experiment(cfg, 5, observer=rec, end_to_end_trials=200)
    warm = make_model(cfg.aero)
    for lev in fresh.levels:  # every state of the run already in the cache
        warm.coefficients(full_parameters(lev.nodes, cfg.problem))
    again = run_experiment(cfg, 5, aero=warm, end_to_end_trials=200)
    assert again.aero_evaluations == fresh.aero_evaluations
    boundary = next(s for s in rec.states if s.stop_reason is not None)  # killed between levels
    resumed = run_experiment(cfg, 5, resume=boundary, end_to_end_trials=200)
    assert [lv.aero_evaluations for lv in resumed.levels] == [
        lv.aero_evaluations for lv in fresh.levels
    ]
    # a duplicate state across levels is counted once over the run
    assert fresh.aero_evaluations <= sum(int(lv.nodes.shape[0]) for lv in fresh.levels)


class _Trap:
    """Unpickling this creates the file ``path`` (what a hostile checkpoint would do)."""

    def __init__(self, path: str) -> None:
        self.path = path

    def __reduce__(self) -> tuple[Any, ...]:
        return (open, (self.path, "w"))


def test_pickles_are_refused_without_being_unpickled(tmp_path: Path) -> None:
    marker = tmp_path / "pwned"
    payload = pickle.dumps({"magic": "morphq-checkpoint", "x": _Trap(str(marker))})
    (tmp_path / LEGACY_CHECKPOINT_NAME).write_bytes(payload)
    with pytest.raises(CheckpointError, match="old pickle format") as err:
        load_checkpoint(tmp_path)
    assert "\n" not in str(err.value)
    (tmp_path / CHECKPOINT_NAME).write_bytes(payload)  # a pickle under the new name
    with pytest.raises(CheckpointError, match="is a pickle"):
        load_checkpoint(tmp_path)
    assert not marker.exists()
    zipped = io.BytesIO()  # a pickled object array inside an archive
    np.savez(zipped, **{"meta.json": np.array([_Trap(str(marker))], dtype=object)})
    (tmp_path / CHECKPOINT_NAME).write_bytes(zipped.getvalue())
    with pytest.raises(CheckpointError, match="not a plain numeric array"):
        load_checkpoint(tmp_path)
    assert not marker.exists()


def test_save_and_load_through_the_run_directory(tmp_path: Path, reference: Any) -> None:
    result, rec = reference
    state = rec.states[3]
    path = save_checkpoint(tmp_path, state, result.config, 5, records=rec.records[:4])
    assert path.name == CHECKPOINT_NAME and not list(tmp_path.glob(".*.tmp"))
    with zipfile.ZipFile(path) as zf:  # plain members only: arrays and the JSON
        assert all(n.endswith(".npy") for n in zf.namelist())
    ck = load_checkpoint(tmp_path, result.config, 5)
    assert ck.version == __version__ and ck.state.episodes == state.episodes
    with pytest.raises(CheckpointError, match="for seed 5, not the requested seed 6"):
        load_checkpoint(tmp_path, result.config, 6)
    other = with_overrides(result.config, ["learning.discount=0.9"])
    with pytest.raises(CheckpointError, match=r"different configuration: learning\.discount"):
        load_checkpoint(tmp_path, other, 5)
    path.unlink()
    with pytest.raises(FileNotFoundError, match="nothing to resume"):
        load_checkpoint(tmp_path)


def test_truncation_is_refused(reference: Any) -> None:
    data = encode(reference[1].states[2])
    for cut in sorted(
        {0, 1, 10, 100, len(data) // 3, len(data) // 2, len(data) - 30, len(data) - 1}
    ):
        with pytest.raises(CheckpointError, match=r"checkpoint 'c\.npz'"):
            decode_checkpoint(data[:cut], "c.npz")


def timed_out(state: RunState) -> RunState:
    """``state`` with fixed wall times, so that its checkpoint has the same length in every run
    (the measured times' decimal digits moved every byte after them by one or two, and a
    failing ``pos`` of one run named another byte in the next)."""
    return dataclasses.replace(state, wall_time_s=0.25, elapsed_s=0.5)


#: Offset of the flag bits of the first central-directory entry in ``timed_out(states[2])``'s
#: checkpoint; bit 0 marks the member encrypted (checked in the test after the next one).
ENCRYPTED_FLAG_AT = 6956


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(pos=st.integers(0, 10**9), bit=st.integers(0, 7))
@example(pos=ENCRYPTED_FLAG_AT, bit=0)  # RuntimeError from zipfile (found by this test)
def test_a_flipped_bit_is_refused_or_harmless(reference: Any, pos: int, bit: int) -> None:
    state = timed_out(reference[1].states[2])
    data = bytearray(encode(state))
    pos %= len(data)
    data[pos] ^= 1 << bit
    try:
        ck = decode_checkpoint(bytes(data))
    except CheckpointError as exc:
        assert "\n" not in str(exc)
        return
    # only bytes outside the payload (zip timestamps, ...) can change without a refusal
    for name in ("q", "nodes", "neighbors", "noted", "policy", "values", "region"):
        np.testing.assert_array_equal(getattr(ck.state, name), getattr(state, name))
    assert ck.state.rng_state == state.rng_state and ck.state.episodes == state.episodes


def test_a_member_marked_encrypted_is_refused_in_one_line(reference: Any, tmp_path: Path) -> None:
    """Bit 0 of a zip entry's flags (encrypted) made zipfile raise RuntimeError asking for a
    password: 8 of the 60024 single-bit flips of this checkpoint, one per central-directory
    entry (found by the hypothesis test above). Now one CheckpointError line naming it."""
    data = encode(timed_out(reference[1].states[2]))
    assert data[ENCRYPTED_FLAG_AT - 8 : ENCRYPTED_FLAG_AT - 4] == b"PK\x01\x02"  # the pin holds
    entries = [i for i in range(len(data)) if data.startswith(b"PK\x01\x02", i)]
    assert len(entries) == 8 and entries[0] + 8 == ENCRYPTED_FLAG_AT
    for at in entries:
        damaged = bytearray(data)
        damaged[at + 8] ^= 1
        with pytest.raises(CheckpointError, match=r"'c\.npz'.*is marked encrypted") as err:
            decode_checkpoint(bytes(damaged), "c.npz")
        assert "\n" not in str(err.value)
    # the other readers of run directories share the check (a level's arrays, coefficients)
    buf = io.BytesIO()
    np.savez(buf, a=np.zeros(3))
    damaged = bytearray(buf.getvalue())
    damaged[damaged.find(b"PK\x01\x02") + 8] ^= 1
    (tmp_path / "level_1.npz").write_bytes(bytes(damaged))
    with pytest.raises(ArchiveError, match=r"member 'a\.npy' is marked encrypted"):
        read_archive(tmp_path / "level_1.npz")


def test_a_changed_byte_of_any_array_fails_the_checksum(reference: Any) -> None:
    arrays, meta = split(encode(reference[1].states[2]))
    for name in sorted(arrays):
        a = {k: v.copy() for k, v in arrays.items()}
        flat = a[name].reshape(-1).view(np.uint8)
        flat[0] ^= 1
        with pytest.raises(CheckpointError, match="SHA-256"):
            decode_checkpoint(repack(a, meta, sign=False))


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda a, m: a.__setitem__("current.q", a["current.q"][:-1]), "current.q has dtype"),
        (lambda a, m: a.__setitem__("current.q", a["current.q"].astype(np.float32)), "dtype f4"),
        (
            lambda a, m: a.__setitem__("current.neighbors", a["current.neighbors"] + 10**6),
            "neighbors has indices outside",
        ),
        (
            lambda a, m: a.__setitem__("current.policy", a["current.policy"] - 5),
            "policy has moves outside",
        ),
        (lambda a, m: a.__setitem__("current.nodes", a["current.nodes"] * np.nan), "non-finite"),
        (lambda a, m: a.__setitem__("current.nodes", a["current.nodes"] + 1e6), "outside"),
        (lambda a, m: a.pop("current.noted"), "lacks current.noted"),
        (lambda a, m: a.__setitem__("evil", np.zeros(3)), "unexpected evil"),
        (lambda a, m: m["state"].__setitem__("level", 7), r"state.level = 7 is out of range"),
        (lambda a, m: m["state"].__setitem__("level", 2), "finished level"),
        (lambda a, m: m["state"].__setitem__("episodes", 10**9), "state.episodes"),
        (lambda a, m: m["state"].__setitem__("episodes", "20"), "must be an integer"),
        (lambda a, m: m["state"].pop("q_updates"), "lacks the field 'q_updates'"),
        (lambda a, m: m.pop("state"), "lacks the field 'state'"),
        (lambda a, m: m["state"]["rng_state"].__setitem__("bit_generator", "MT19937"), "rng_state"),
        (lambda a, m: m["state"]["rng_state"]["state"].__setitem__("state", -1), "out of range"),
        (lambda a, m: m["state"].__setitem__("stop_reason", "rm -rf"), "stop_reason"),
        (lambda a, m: m["records"].append({"level": 1}), "lacks the field"),
        (lambda a, m: m["config"]["grid"].__setitem__("nodes", [30, 40, 50]), "configuration"),
        (lambda a, m: m["config"]["learning"].__setitem__("discount", "x"), "configuration"),
        (lambda a, m: m.__setitem__("version", "0.0.1"), "written by morphq 0.0.1"),
        (lambda a, m: m.__setitem__("format", 1), "checkpoint format 1"),
        (lambda a, m: m.__setitem__("magic", "other"), "not a morphq checkpoint"),
        (lambda a, m: m.__setitem__("level_episodes", {"9": 1}), "level_episodes"),
    ],
)
def test_validated_fields_are_refused_even_with_a_valid_checksum(
    reference: Any, change: Any, match: str
) -> None:
    rec = reference[1]
    arrays, meta = split(encode(rec.states[2], rec.records[:3]))
    change(arrays, meta)
    with pytest.raises(CheckpointError, match=match) as err:
        decode_checkpoint(repack(arrays, meta), "run/checkpoint.npz")
    assert "\n" not in str(err.value) and "run/checkpoint.npz" in str(err.value)


def test_a_second_level_checkpoint_checks_the_finished_level(reference: Any) -> None:
    rec = reference[1]
    state = next(s for s in rec.states if s.level == 2)
    arrays, meta = split(encode(state))
    assert "level1.q" in arrays
    arrays["level1.neighbors"] = arrays["level1.neighbors"].copy()
    arrays["level1.neighbors"][0, 0] = -7
    with pytest.raises(CheckpointError, match=r"level1\.neighbors"):
        decode_checkpoint(repack(arrays, meta))


def test_no_pickle_module_use_in_the_readers() -> None:
    """Nothing in the run store (which reads run directories back) imports pickle."""
    src = Path(__file__).resolve().parents[2] / "src" / "morphq" / "experiment" / "store"
    names = sorted(p.name for p in src.glob("*.py"))
    assert {"checkpoint.py", "npz.py", "read.py"} <= set(names)
    for name in names:
        text = (src / name).read_text(encoding="utf-8")
        assert "import pickle" not in text and "allow_pickle=True" not in text, name
    assert os.sep  # keep os imported for platform-neutral paths


def test_a_resigned_goal_mask_that_contradicts_the_values_is_refused(reference: Any) -> None:
    """Issue 17: the checksum has no key, so an edited pseudogoal mask (re-signed) must be
    refused by consistency with the stored values and the level's goal range."""
    rec = reference[1]
    state = next(s for s in rec.states if s.level == 2)
    arrays, meta = split(encode(state))
    decode_checkpoint(repack(arrays, meta))  # the untouched file resumes
    goal = arrays["level1.goal"].copy()
    k = int(np.flatnonzero(~goal)[0])
    goal[k] = True  # one more pseudogoal than the values give
    arrays["level1.goal"] = goal
    meta["finished"][0]["pseudogoals"] = int(goal.sum())  # the count edited to match
    with pytest.raises(CheckpointError, match=r"level1\.goal contradicts the values"):
        decode_checkpoint(repack(arrays, meta))
    arrays["level1.goal"] = ~goal | goal  # every node a pseudogoal
    meta["finished"][0]["pseudogoals"] = int(goal.size)
    with pytest.raises(CheckpointError, match="contradicts"):
        decode_checkpoint(repack(arrays, meta))


def test_an_unsupported_zip_version_is_refused_in_one_line(reference: Any) -> None:
    """A flipped bit in the central directory's "version needed" field made zipfile raise
    NotImplementedError (found by the hypothesis test above): now one CheckpointError line."""
    data = bytearray(encode(reference[1].states[2]))
    central = data.find(b"PK\x01\x02")
    data[central + 6] = 109  # "zip file version 10.9"
    with pytest.raises(CheckpointError, match="not a NumPy archive"):
        decode_checkpoint(bytes(data))
