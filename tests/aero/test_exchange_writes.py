"""The Selig writers of :mod:`morphq.aero.exchange` keep the output guarantees of
:mod:`morphq._output`: nothing but a regular file replaced, nothing half written."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from morphq.aero.config import AeroConfig
from morphq.aero.coords import read_coordinates
from morphq.aero.exchange import write_selig, write_shapes
from morphq.aero.naca import naca4_coordinates

STATES = np.array([[12.0, 2.0, 40.0, 2.0], [15.0, 1.0, 40.0, 0.0]])


def test_write_selig_never_replaces_a_fifo(tmp_path: Path) -> None:
    """A FIFO was renamed over (os.replace): the pipe a reader waits on was gone."""
    fifo = tmp_path / "shape.dat"
    os.mkfifo(fifo)
    with pytest.raises(ValueError, match="is a FIFO"):
        write_selig(fifo, naca4_coordinates(12, 2, 40, panels=40))
    assert fifo.is_fifo() and os.listdir(tmp_path) == ["shape.dat"]


def test_write_selig_writes_what_reads_back(tmp_path: Path) -> None:
    nodes = naca4_coordinates(12, 2, 40, panels=40)
    path = write_selig(tmp_path / "a.dat", nodes, "NACA 2412")
    back = read_coordinates(path)
    assert back.name == "NACA 2412"
    np.testing.assert_allclose(back.nodes, nodes, atol=1e-10)


def test_write_shapes_is_all_or_nothing(tmp_path: Path) -> None:
    """A write that fails (here: index.csv is a directory) leaves no shape, no temporary file
    and the old files as they were: the .dat files were written one by one before the index
    failed, and the index's temporary file was left behind."""
    out = tmp_path / "shapes"
    out.mkdir()
    (out / "index.csv").mkdir()
    (out / "s0.dat").write_text("GOOD\n")
    with pytest.raises(ValueError, match=r"index\.csv' is a directory"):
        write_shapes(out, STATES, AeroConfig(panels=40), ["s0", "s1"])
    assert sorted(os.listdir(out)) == ["index.csv", "s0.dat"]
    assert (out / "s0.dat").read_text() == "GOOD\n"


def test_write_shapes_removes_the_directory_it_made_on_failure(tmp_path: Path) -> None:
    out = tmp_path / "new" / "shapes"
    with pytest.raises(ValueError, match="2 file names for 1 shapes"):
        write_shapes(out, STATES[:1], AeroConfig(panels=40), ["a", "b"])
    assert not (tmp_path / "new").exists()  # refused before anything is made

    def fail(*args: object, **kwargs: object) -> str:
        raise OSError(28, "No space left on device")

    out = tmp_path / "made" / "shapes"
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Path, "write_text", fail)
        with pytest.raises(OSError, match="No space left on device"):
            write_shapes(out, STATES, AeroConfig(panels=40), ["s0", "s1"])
    assert os.listdir(tmp_path) == []  # both directories it made removed


@pytest.mark.parametrize(
    ("name", "message"),
    [("afile", "exists and is not a directory"), ("afile/x", "is a file, so")],
)
def test_write_shapes_refuses_what_cannot_be_a_directory(
    tmp_path: Path, name: str, message: str
) -> None:
    (tmp_path / "afile").write_text("GOOD\n")
    with pytest.raises(ValueError, match=message):
        write_shapes(tmp_path / name, STATES, AeroConfig(panels=40), ["s0", "s1"])
    assert (tmp_path / "afile").read_text() == "GOOD\n" and os.listdir(tmp_path) == ["afile"]


def test_write_shapes_writes_every_shape_and_the_index(tmp_path: Path) -> None:
    out = tmp_path / "a" / "shapes"  # missing parents are made
    paths = write_shapes(out, STATES, AeroConfig(panels=40), ["s0", "s1"], {"cl": [0.1, 0.2]})
    assert paths == [out / "s0.dat", out / "s1.dat"]
    assert sorted(os.listdir(out)) == ["index.csv", "s0.dat", "s1.dat"]
    lines = (out / "index.csv").read_text().splitlines()
    assert lines[0] == "file,thickness,camber,camber_pos,incidence,cl"
    assert lines[2] == "s1.dat,15.0,1.0,40.0,0.0,0.2"
    assert read_coordinates(out / "s0.dat").name.startswith("morphq t=12.000%")
