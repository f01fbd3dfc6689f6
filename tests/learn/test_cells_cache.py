"""The on-disk cache of the Voronoi cell shares (morphq.learn.cells): same numbers, safe files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from morphq.grid.points import sample_nodes
from morphq.learn import cells
from morphq.learn.cells import cell_shares


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv("MORPHQ_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache" / "cell_shares"


def nodes() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    lower, upper = np.array([10.0, 0.0]), np.array([18.0, 5.0])
    return sample_nodes("halton", 40, lower, upper), lower, upper


def test_cached_shares_are_the_computed_ones_bit_for_bit(cache: Path) -> None:
    pts, lo, hi = nodes()
    fresh = cell_shares(pts, lo, hi, cache=False)
    assert not cache.exists()
    first = cell_shares(pts, lo, hi)
    assert len(list(cache.glob("*.npz"))) == 1
    calls = []
    real = cells._cell_volumes
    try:
        cells._cell_volumes = lambda uk: calls.append(uk) or real(uk)  # type: ignore[assignment]
        again = cell_shares(pts, lo, hi)
    finally:
        cells._cell_volumes = real  # type: ignore[assignment]
    assert not calls  # read back, not recomputed
    assert fresh.tobytes() == first.tobytes() == again.tobytes()


def test_other_nodes_or_box_get_their_own_entry(cache: Path) -> None:
    pts, lo, hi = nodes()
    a = cell_shares(pts, lo, hi)
    b = cell_shares(pts[:30], lo, hi)
    c = cell_shares(pts, lo, hi + 1.0)
    assert len(list(cache.glob("*.npz"))) == 3
    assert a.shape == (40,) and b.shape == (30,) and not np.array_equal(a, c)


@pytest.mark.parametrize("damage", ["garbage", "truncated", "other_values", "wrong_shape"])
def test_a_damaged_file_is_not_used_and_is_rewritten(cache: Path, damage: str) -> None:
    pts, lo, hi = nodes()
    want = cell_shares(pts, lo, hi, cache=False)
    cell_shares(pts, lo, hi)
    (path,) = cache.glob("*.npz")
    if damage == "garbage":
        path.write_bytes(b"not a zip file")
    elif damage == "truncated":
        path.write_bytes(path.read_bytes()[:100])
    else:
        with np.load(path) as data:
            vols, check = data["volumes"], data["checksum"]
        vols = vols * 0.5 if damage == "other_values" else vols[:-1]
        np.savez(path, volumes=vols, checksum=check)  # the checksum no longer matches
    got = cell_shares(pts, lo, hi)
    assert got.tobytes() == want.tobytes()
    assert (
        cells._read_volumes(path, cells._shares_key(cells.unit_coordinates(pts, lo, hi)), 40)
        is not None
    )


def test_an_unwritable_cache_directory_only_means_no_cache(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("a file where the directory would go")
    monkeypatch.setenv("MORPHQ_CACHE_DIR", str(blocker))
    pts, lo, hi = nodes()
    assert cell_shares(pts, lo, hi).tobytes() == cell_shares(pts, lo, hi, cache=False).tobytes()
    assert blocker.read_text().startswith("a file")


def test_the_cache_directory_follows_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MORPHQ_CACHE_DIR", "/somewhere/m")
    assert cells.cache_dir() == Path("/somewhere/m")
    monkeypatch.delenv("MORPHQ_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", "/xdg")
    assert cells.cache_dir() == Path("/xdg/morphq")
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert cells.cache_dir() == Path.home() / ".cache" / "morphq"


def test_the_cache_keeps_the_most_recently_used_files_only(
    cache: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import os

    monkeypatch.setattr(cells, "CACHE_FILES", 3)
    lo, hi = np.zeros(2), np.ones(2)
    sets = [sample_nodes("scrambled_halton", 12, lo, hi, seed=s) for s in range(6)]
    for pts in sets[:3]:
        cell_shares(pts, lo, hi)
        for path in cache.glob("*.npz"):  # make the order of use unambiguous
            os.utime(path, ns=(path.stat().st_mtime_ns - 10**9,) * 2)
    cell_shares(sets[0], lo, hi)  # read: the most recently used now
    for pts in sets[3:5]:
        cell_shares(pts, lo, hi)
    kept = {p.name for p in cache.glob("*.npz")}
    assert len(kept) == 3
    key = cells._shares_key
    names = [f"{key(cells.unit_coordinates(pts, lo, hi))}.npz" for pts in sets]
    assert names[0] in kept and names[3] in kept and names[4] in kept
    assert not list(cache.glob(".tmp-*"))


def test_morphq_no_cache_turns_it_off(cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    pts, lo, hi = nodes()
    monkeypatch.setenv("MORPHQ_NO_CACHE", "1")
    first = cell_shares(pts, lo, hi)
    assert not cache.exists()
    monkeypatch.setenv("MORPHQ_NO_CACHE", "0")
    assert cell_shares(pts, lo, hi).tobytes() == first.tobytes()
    assert len(list(cache.glob("*.npz"))) == 1
