"""The flight animation labels a run's own coefficients: cl and cm for an airfoil's run, the
objective's name for a run of a user's objective (issue 21)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest


def _objective(x: np.ndarray) -> np.ndarray:
    return x[:, 0] + 0.5 * x[:, 1]


@pytest.fixture(scope="module")
def objective_flight(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    from doubles import objective_config
    from morphq.experiment.control import MorphController
    from morphq.experiment.store.write import write_run
    from morphq.learn.control.flight import fly
    from morphq.learn.driver import learn

    config = objective_config(
        [0, 0], [1, 1], 0.8, initial_range=0.1, nodes=(40, 80), axis_names=("u", "v")
    )
    run = tmp_path_factory.mktemp("objective") / "run"
    write_run(run, learn(_objective, config, seed=0))
    ctl = MorphController.from_run(run, objective=_objective)
    return ctl, fly(ctl, [{"c": 0.8}], {"u": 0.1, "v": 0.1})


def _texts(fig) -> list[str]:  # type: ignore[no-untyped-def]
    out = []
    for ax in fig.axes:
        out += [ax.get_xlabel(), ax.get_ylabel(), ax.get_title(loc="left")]
        legend = ax.get_legend()
        if legend is not None:
            out += [t.get_text() for t in legend.get_texts()]
    return [t for t in out if t]


def test_objective_flight_is_labelled_with_the_objective(objective_flight, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """No "cl" or "cm" anywhere on a user's objective's animation: its name c, its own axes u
    and v (no chord units), its state traced where an airfoil's section would be."""
    from morphq.plotting.morph import flight_animation

    ctl, flight = objective_flight
    anim = flight_animation(flight, ctl)
    anim.render(len(anim) - 1)  # lays out and draws the last frame (the title set)
    texts = _texts(anim.fig)
    assert "objective value c" in texts and "required c" in texts and "c" in texts
    assert not [t for t in texts if "cl" in t.split() or "cm" in t.split() or "chord" in t]
    title = anim.fig.axes[0].get_title(loc="left")
    assert f"c {flight.cl[-1]:.4f}" in title and " cl " not in title
    assert {"u (0 to 1)", "v (0 to 1)"} <= set(texts)
    trace = anim.fig.axes[2].get_lines()
    drawn = next(ln for ln in trace if ln.get_label() == "c")
    np.testing.assert_allclose(drawn.get_ydata(), _objective(flight.states), atol=1e-12)
    required = next(ln for ln in trace if ln.get_label() == "required c")
    assert np.all(np.asarray(required.get_ydata()) == 0.8)  # the requirement, not NaN
    anim.save_png(tmp_path / "frame.png")
    assert (tmp_path / "frame.png").stat().st_size > 1000
