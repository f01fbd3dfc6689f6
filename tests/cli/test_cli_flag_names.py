"""A refusal names what the user typed: the flag (``--panels``), not the configuration key it
sets (``aero.panels``); a value from a TOML file or ``--set`` keeps its key. The same bound is
worded the same on every command (``--seed must be an integer >= 0``)."""

from __future__ import annotations

from pathlib import Path

import pytest

from morphq.cli import main

AERO = ["aero", "--thickness", "12"]


def _refusal(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    """The one line ``morphq`` prints on stderr refusing ``argv`` (exit 2), without its prefix."""
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    command = argv[0]
    assert err.startswith(f"morphq {command}: error: "), err
    return err.removeprefix(f"morphq {command}: error: ").strip()


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["--panels", "10"], "--panels must be an integer in [20, 2000], got 10"),
        (["--panels", "-5"], "--panels must be an integer in [20, 2000], got -5"),
        (["--model", "vortex", "--mach", "0.6"], "--mach must be in [0, 0.5], got 0.6"),
        (["--model", "vortex", "--mach", "-1"], "--mach must be in [0, 0.5], got -1"),
        (["--mach", "nan"], "--mach must be a finite number, got nan"),
        (["--mach", "inf"], "--mach must be a finite number, got inf"),
        (["--reynolds", "-5"], "--re must be in [0, 1e+09], got -5"),
        (["--model", "xfoil", "--re", "2e9"], "--re must be in [0, 1e+09], got 2e+09"),
        (["--model", "xfoil", "--re", "nan"], "--re must be a finite number, got nan"),
        (
            ["--mach", "0.3"],
            "--mach > 0 needs --model 'vortex', 'xfoil' (Karman-Tsien) or 'neuralfoil' "
            "(Prandtl-Glauert); the doublet method is incompressible",
        ),
        (
            ["--re", "1e6"],
            "--re > 0 (viscous) needs --model 'xfoil' or 'neuralfoil', got 'doublet'",
        ),
        (
            ["--naca-style", "xfoil", "--closed-te"],
            "--naca-style 'xfoil' builds XFOIL's open trailing edge (-0.1015): drop --closed-te",
        ),
        (["--ncrit", "50"], "--ncrit must be in [0.01, 30], got 50"),
        (["--thickness", "50"], "--thickness must be in [0.01, 40], got 50"),
        (["--camber", "nan"], "--camber must be a finite number in [0, 9.5], got nan"),
        (["--camber-pos", "inf"], "--camber-pos must be a finite number, got inf"),
        (["--camber", "2", "--camber-pos", "95"], "--camber-pos must be in [10, 90], got 95"),
        (["--alpha", "40"], "--alpha must be in [-30, 30], got 40"),
        (["--alpha", "-40:0:5"], "--alpha must be in [-30, 30], got -40"),
    ],
)
def test_aero_names_its_flags(
    args: list[str], expected: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert _refusal([*AERO, *args], capsys) == expected


def test_aero_naca_digits_are_named_as_naca(capsys: pytest.CaptureFixture[str]) -> None:
    """A thickness out of range that ``--naca`` gave is --naca's, not --thickness's."""
    message = _refusal(["aero", "--naca", "0050"], capsys)
    assert message == "--naca '0050': thickness must be in [0.01, 40], got 50"


def test_aero_coords_panels_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    dat = tmp_path / "a.dat"
    dat.write_text("a\n1 0\n0.5 0.05\n0 0\n0.5 -0.05\n1 0\n")
    message = _refusal(["aero", "--coords", str(dat), "--panels", "3000"], capsys)
    assert message == "--panels must be an integer in [20, 2000], got 3000"


OBJECTIVE = """\
def ridge(x):
    return x[:, 0] + x[:, 1]
"""


@pytest.fixture
def objective(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """``learn --objective`` of a module in the current directory, with a 2-D box."""
    (tmp_path / "flag_names_objective.py").write_text(OBJECTIVE)
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    return ["learn", "--objective", "flag_names_objective:ridge", "--out", str(tmp_path / "r")]


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (
            ["--lower", "0", "0", "--upper", "1", "1", "--target", "0.5", "--axes", "a"],
            "--lower, --upper and --axes must give one value per axis of the box each, got "
            "--lower 2, --upper 2, --axes 1",
        ),
        (
            ["--lower", "0", "0", "--upper", "1", "--target", "0.5"],
            "--lower and --upper must give one value per axis of the box each, got --lower 2, "
            "--upper 1",
        ),
        (
            ["--lower", "0", "0", "--upper", "1", "1", "--target", "0.5", "--axes", "a", "a"],
            "--axes must not repeat an axis, got ['a', 'a']",
        ),
        (
            ["--lower", "1", "0", "--upper", "0", "1", "--target", "0.5"],
            "--lower must be below --upper for x0, got 1 >= 0",
        ),
        (
            ["--lower", "nan", "0", "--upper", "1", "1", "--target", "0.5"],
            "--lower for x0 must be a finite number, got nan",
        ),
        (
            ["--lower", "0", "0", "--upper", "1", "1", "--target", "inf"],
            "--target must be a finite number, got inf",
        ),
        (
            ["--lower", "0", "0", "--upper", "1", "1", "--target", "0.5", "--initial-range", "-1"],
            "--initial-range must be > 0, got -1",
        ),
        (  # from --set: the key is what the user typed
            [
                "--lower",
                "0",
                "0",
                "--upper",
                "1",
                "1",
                "--target",
                "0.5",
                "--set",
                "goal.initial_range=-1",
            ],
            "goal.initial_range must be > 0, got -1",
        ),
    ],
)
def test_learn_objective_names_its_flags(
    objective: list[str], args: list[str], expected: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert _refusal([*objective, *args], capsys) == expected


def test_learn_alpha_is_named_as_alpha(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["learn", "--goals", "0.3:0.5:0.1", "--alpha", "0,40", "--out", str(tmp_path / "g")]
    assert _refusal(argv, capsys) == "--alpha must be in [-30, 30], got 40"
    assert not (tmp_path / "g").exists()


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["learn", "--set", "aero.panels=10"], "aero.panels must be an integer in [20, 2000]"),
        (["learn", "--set", "problem.incidence=40"], "problem.incidence must be in [-30, 30]"),
    ],
)
def test_a_key_set_with_set_keeps_its_name(
    argv: list[str], expected: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert _refusal(argv, capsys).startswith(expected)


def test_a_config_file_refusal_keeps_the_key(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    toml = tmp_path / "c.toml"
    toml.write_text("[aero]\nmach = 0.6\nmodel = 'vortex'\n")
    message = _refusal(["nodes", "--config", str(toml)], capsys)
    assert message == "aero.mach must be in [0, 0.5], got 0.6"


@pytest.mark.parametrize("command", ["learn", "nodes"])
def test_config_directory_is_named_a_directory(
    command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    message = _refusal([command, "--config", str(tmp_path)], capsys)
    assert message.startswith(f"config file {str(tmp_path)!r} is a directory: give a TOML file")
    assert "not found" not in message


def test_a_missing_config_is_still_not_found(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    missing = tmp_path / "none.toml"
    assert _refusal(["learn", "--config", str(missing)], capsys).startswith(
        f"config file {str(missing)!r} not found"
    )


@pytest.mark.parametrize(
    ("argv", "expected"),
    [
        (["learn", "--seed", "-1"], "--seed must be an integer >= 0, got -1"),
        (["nodes", "--seed", "-1"], "--seed must be an integer >= 0, got -1"),
        (["study", "--seeds", "-1"], "--seeds must be integers >= 0 or ranges like 0-9"),
        (["tune", "--seeds", "0,-1"], "--seeds must be integers >= 0 or ranges like 0-9"),
        (["study", "--seeds", "1,1"], "--seeds must not repeat, got '1,1'"),
    ],
)
def test_the_same_bound_reads_the_same(
    argv: list[str], expected: str, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    assert _refusal([*argv, "--out", str(tmp_path / "o")], capsys).startswith(expected)


def test_one_sided_bounds_are_worded_as_inequalities() -> None:
    from morphq._validate import check_int, check_range

    with pytest.raises(ValueError, match=r"^n must be an integer >= 2, got 1$"):
        check_int("n", 1, 2, None)
    with pytest.raises(ValueError, match=r"^n must be an integer <= 5, got 6$"):
        check_int("n", 6, None, 5)
    with pytest.raises(ValueError, match=r"^r must be > 0, got 0$"):
        check_range("r", 0.0, 0.0, None, low_open=True)
    with pytest.raises(ValueError, match=r"^r must be >= 0, got -1$"):
        check_range("r", -1.0, 0.0, None)
    with pytest.raises(ValueError, match=r"^r must be < 1, got 1$"):
        check_range("r", 1.0, None, 1.0, high_open=True)
    with pytest.raises(ValueError, match=r"^n must be an integer in \[2, 5\], got 6$"):
        check_int("n", 6, 2, 5)


@pytest.mark.parametrize("command", ["control", "fly"])
@pytest.mark.parametrize("alpha", ["nan", "inf"])
def test_control_and_fly_alpha_must_be_finite(
    command: str, alpha: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Refused before the run directory is read (it does not exist here)."""
    argv = [command, str(tmp_path / "run"), "--start", "t=12", "--alpha", alpha]
    argv += ["--goal", "cl=0.4"] if command == "control" else ["--schedule", "s.csv"]
    assert _refusal(argv, capsys) == f"--alpha must be a finite number, got {alpha}"


def test_one_objective_flag_is_singular(capsys: pytest.CaptureFixture[str]) -> None:
    message = _refusal(["learn", "--initial-range", "1"], capsys)
    assert message == "--initial-range describes an objective's problem: give --objective too"
