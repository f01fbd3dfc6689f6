"""Selig and Lednicer coordinate files: parsing, orientation, normalisation, bad files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from morphq.aero.coords import normalise_contour, parse_coordinates, read_coordinates
from morphq.aero.naca import naca4_coordinates
from morphq.aero.panels import solve_doublet

DATA = Path(__file__).resolve().parents[1] / "data"


def _selig_text(nodes: np.ndarray, name: str | None = "test") -> str:
    body = "".join(f"{x:.10f} {z:.10f}\n" for x, z in nodes[::-1])
    return (f"{name}\n" if name else "") + body


def test_selig_and_lednicer_give_the_same_airfoil() -> None:
    s = read_coordinates(DATA / "naca2412_60_selig.dat")
    led = read_coordinates(DATA / "naca2412_60_lednicer.dat")
    assert (s.format, led.format) == ("selig", "lednicer")
    assert s.name.startswith("NACA 2412") and s.panels == led.panels == 60
    assert not s.normalised and not led.normalised
    np.testing.assert_array_equal(s.nodes, led.nodes)
    # the files hold the generator's points rounded to 6 decimals
    np.testing.assert_allclose(s.nodes, naca4_coordinates(12, 2, 40, panels=60), atol=5.1e-7)


def test_file_solves_like_the_naca_section() -> None:
    s = read_coordinates(DATA / "naca2412_60_selig.dat")
    a = solve_doublet(s.nodes, 3.0)
    b = solve_doublet(naca4_coordinates(12, 2, 40, panels=60), 3.0)
    # the 6-decimal rounding of the file moves cl by 2e-5 (the short trailing-edge panels)
    assert a.cl[0] == pytest.approx(b.cl[0], abs=5e-5)


def test_plain_file_without_name_and_either_orientation() -> None:
    nodes = naca4_coordinates(12, 0, 40, panels=40)
    plain = parse_coordinates(_selig_text(nodes, name=None), source="x.dat")
    assert plain.name == "x.dat"
    np.testing.assert_allclose(plain.nodes, nodes, atol=1e-10)
    # given clockwise (morphq's order) instead of Selig's, the result is the same
    text = "name\n" + "".join(f"{x:.10f} {z:.10f}\n" for x, z in nodes)
    np.testing.assert_allclose(parse_coordinates(text).nodes, nodes, atol=1e-10)


@settings(max_examples=30, deadline=None)
@given(
    scale=st.floats(0.1, 100),
    angle=st.floats(-30, 30),
    dx=st.floats(-5, 5),
    dz=st.floats(-5, 5),
)
def test_normalisation_undoes_a_similarity_transform(
    scale: float, angle: float, dx: float, dz: float
) -> None:
    # symmetric section: its leading edge (0, 0) is the point farthest from the trailing edge
    nodes = naca4_coordinates(12, 0, 40, panels=40)
    c, s = np.cos(np.deg2rad(angle)), np.sin(np.deg2rad(angle))
    moved = scale * nodes @ np.array([[c, s], [-s, c]]) + [dx, dz]
    rot = np.array([[c, s], [-s, c]])
    chord = normalise_contour(moved[::-1], rotate=True)
    if not chord.normalised:  # already unit chord within the tolerance (hypothesis: 0.99999)
        from morphq.aero.coords import _TOL

        np.testing.assert_allclose(chord.nodes, nodes, atol=2 * _TOL)
    else:
        np.testing.assert_allclose(chord.nodes, nodes, atol=1e-9)
    # the file's frame: translation and scale undone, the rotation kept and reported
    own = normalise_contour(moved[::-1])
    assert not own.rotated and own.chord_angle == pytest.approx(-angle, abs=1e-9)
    np.testing.assert_allclose(own.nodes, nodes @ rot, atol=1e-9 if own.normalised else 3e-3)


def test_the_file_frame_is_kept_as_xfoil_keeps_it() -> None:
    # a unit-chord file whose chord line is not the x axis (the leading edge above it)
    nodes = naca4_coordinates(12, 2, 40, panels=60)
    tilted = nodes.copy()
    tilted[:, 1] += 0.004 * (1.0 - tilted[:, 0])  # LE 0.004 up, TE unchanged
    air = parse_coordinates(_selig_text(tilted), source="t.dat")
    assert not air.normalised and not air.rotated
    np.testing.assert_allclose(air.nodes, tilted, atol=1e-10, rtol=0)
    assert air.chord_angle == pytest.approx(np.degrees(np.arctan2(0.004, 1.0)), rel=1e-3)
    rot = parse_coordinates(_selig_text(tilted), source="t.dat", rotate=True)
    assert rot.rotated and rot.normalised and rot.chord_angle == air.chord_angle
    te = 0.5 * (rot.nodes[0] + rot.nodes[-1])
    np.testing.assert_allclose(te, [1.0, 0.0], atol=1e-12)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("name\n1.0 0.0\n0.5 abc\n", r"line 3: expected two numbers 'x y', got '0.5 abc'"),
        ("name\n1.0 0.0 3.0\n", r"line 2: expected two numbers"),
        ("name\n", "holds no coordinates"),
        (
            "name\n1 0\n0.5 0.1\n0 0\n0.5 -0.1\n1 0\n",
            r"has 5 points; panels .* \[20, 2000\], got 4",
        ),
        (
            "name\n30. 30.\n0 0\n1 0\n",
            r"Lednicer header \(line 2\) announces 30 upper and 30 lower",
        ),
    ],
)
def test_malformed_files(text: str, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        parse_coordinates(text, source="f.dat")


def test_open_contour() -> None:
    nodes = naca4_coordinates(12, 2, 40, panels=40)[:-5]  # upper surface stops at x ~ 0.96
    with pytest.raises(ValueError, match=r"f.dat is open: .* chords apart, at most 0.02"):
        parse_coordinates(_selig_text(nodes), source="f.dat")


def test_self_intersecting_contour() -> None:
    nodes = naca4_coordinates(12, 2, 40, panels=40)
    nodes[[10, 30]] = nodes[[30, 10]]  # a lower and an upper point swapped: edges cross
    with pytest.raises(ValueError, match=r"f.dat is self-intersecting: the edge from line \d+"):
        parse_coordinates(_selig_text(nodes), source="f.dat")


def test_repeated_point() -> None:
    nodes = naca4_coordinates(12, 2, 40, panels=40)
    nodes = np.insert(nodes, 5, nodes[5], axis=0)
    with pytest.raises(ValueError, match=r"line \d+: repeats the point of the line before"):
        parse_coordinates(_selig_text(nodes), source="f.dat")


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match=r"coordinate file .*nope\.dat' not found"):
        read_coordinates(tmp_path / "nope.dat")
