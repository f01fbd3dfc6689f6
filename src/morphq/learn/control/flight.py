"""Commanding the controller: one requirement (:func:`control`), or a schedule (:func:`fly`).

:func:`control` morphs from a start shape to one requirement
(:func:`morphq.learn.control.morph.reach`: the nearest learned goals, the final search, learning
on demand) and then, with a preference, on to the best shape within tolerance
(:func:`morphq.learn.control.prefer.prefer_path`). :func:`fly` does the same for each
requirement of a schedule in turn, each segment starting where the previous one ended, and
gives the whole path as arrays (:class:`Flight`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq.learn.control.morph import Command, Controller, MorphPath, reach
from morphq.learn.control.prefer import check_route, prefer_path

__all__ = ["Flight", "check_refine", "control", "fly"]


def control(
    controller: Controller,
    start: ArrayLike | Mapping[str, float],
    goal: Mapping[str, float] | float,
    *,
    search: bool = True,
    tolerance: float | Mapping[str, float] | None = None,
    learn: bool | None = None,
    prefer: str | None = None,
    reynolds: float | None = None,
    prefer_refine: bool = False,
    prefer_route: str = "any",
) -> MorphPath:
    """Morph from ``start`` to the requirement ``goal``.

    Parameters
    ----------
    controller : Controller
        From ``morphq.experiment.control.MorphController.from_run``.
    start : array_like, shape (N,), or mapping
        The start shape, in D (e.g. ``{"thickness": 12, "camber": 1}``).
    goal : mapping or float
        The requirement (``{"cl": 0.45}``); a float is a value of the run's goal coefficient.
    search : bool
        Use the final search (module docstring); False follows the learned policies only.
    tolerance : float or mapping, optional
        The tolerance on each required coefficient (``{"cl": 0.005, "cm": 0.01}``); default
        the run's final goal range on each (:meth:`Controller.tolerances`).
    learn : bool, optional
        What to do where no learned goal's controller reaches the requirement (and it is not
        a learned goal itself): True learns it into the goal set's run directory and follows
        it (:meth:`Controller.learn_goal`); False refuses
        (:class:`~morphq.learn.control.morph.NotCoveredError`,
        naming the spacing that would cover it); None (default) returns the path that ends
        nearest, not reached.
    prefer : {"min-cd", "min-abs-cm", "min-travel"}, optional
        Once the requirement is met, move on to the best shape within tolerance that the
        learned graph reaches (:func:`morphq.learn.control.prefer.prefer_path`).
    reynolds : float, optional
        The Reynolds number of ``"min-cd"`` (:meth:`Controller.preference_cost`).
    prefer_refine : bool
        With ``prefer``: once the requirement is met, choose also among the nodes within
        tolerance of a goal learned with more nodes along the band
        (:meth:`Controller.refined_goal`: learned into the run where none is near yet,
        reused after), so the preferred shape is at least as good as without it.
    prefer_route : {"band", "any"}
        With ``prefer``: ``"any"`` (default) lets the way to the preferred shape leave the
        band and come back; ``"band"`` moves on through shapes within tolerance only, so the
        requirement once met is kept (:func:`morphq.learn.control.prefer.prefer_path`).

    Returns
    -------
    MorphPath

    Raises
    ------
    ValueError
        For a start outside D, an unknown goal coefficient, a goal outside the learned
        range, or a bad tolerance; ``prefer_refine`` without ``prefer`` or with
        ``learn=False``; an unknown ``prefer_route``;
        :class:`~morphq.learn.control.morph.NotCoveredError` (with ``learn=False``).

    Examples
    --------
    >>> ctl = MorphController.from_run("runs/goals")  # doctest: +SKIP
    >>> path = control(ctl, {"thickness": 12, "camber": 1}, {"cl": 0.45})  # doctest: +SKIP
    >>> path.reached, path.moves  # doctest: +SKIP
    (True, 17)
    """
    if not isinstance(goal, Mapping):
        goal = {controller.first: float(goal)}
    req = controller.check_requirement(goal)
    tol = controller.tolerances(tolerance)
    x = controller.check_start(start)
    check_route(prefer_route)
    check_refine(prefer_refine, [prefer], learn, [controller])
    cost = None if prefer is None else controller.preference_cost(prefer, reynolds)
    cl0, cm0 = (float(v[0]) for v in controller.coefficients(x[None, :]))
    command = Command(x, cl0, cm0, req, tol)
    return _segment(
        controller,
        command,
        search=search,
        learn=learn,
        prefer=prefer,
        cost=cost,
        refine=prefer_refine,
        route=prefer_route,
    )


def check_refine(
    refine: bool,
    prefer: Sequence[str | None],
    learn: bool | None,
    controllers: Sequence[Controller] = (),
) -> None:
    """Refuse ``prefer_refine`` without any preference, with ``learn=False``, or on a
    controller that is not a goal set's (it cannot learn)."""
    if not refine:
        return
    if any(not c.goal_set for c in controllers):
        raise ValueError(
            "--prefer-refine learns a goal along the band into a goal set's run directory; "
            "this run is a single goal's (learn a set with morphq learn --goals)"
        )
    if all(p is None for p in prefer):
        raise ValueError(
            "--prefer-refine needs --prefer (or a prefer column): it refines the band a "
            "preference chooses along"
        )
    if learn is False:
        raise ValueError(
            "--prefer-refine learns a goal with more nodes along the band into the run; "
            "drop --no-learn to use it"
        )


def _segment(
    ctl: Controller,
    command: Command,
    *,
    search: bool,
    learn: bool | None,
    prefer: str | None,
    cost: tuple[Any, str] | None,
    refine: bool = False,
    route: str = "any",
) -> MorphPath:
    """One requirement: :func:`~morphq.learn.control.morph.reach`, then the preference
    (with ``refine``, also along a goal with more nodes on the band)."""
    path = reach(ctl, command, search=search, learn=learn)
    if prefer is None or cost is None:
        return path
    refined = None
    if refine and path.reached:
        refined = ctl.refined_goal(command.requirement, command.tolerances)
    return prefer_path(ctl, path, prefer, *cost, refined=refined, route=route)


@dataclass(frozen=True, eq=False)
class Flight:
    """A flight through a schedule of requirements: the segments and the whole path as arrays.

    Attributes
    ----------
    segments : tuple of MorphPath
        One per requirement; each starts at the previous one's final shape.
    segment, level : ndarray of int, shape (m,)
        Segment (0-based) and level of every shape of the whole path (the start is segment 0).
    states : ndarray, shape (m, N)
    cl, cm : ndarray, shape (m,)
    kinds : tuple of str, length m
    target_cl, target_cm : ndarray, shape (m,)
        The requirement in force at each shape (NaN where a coefficient is not required).
    """

    state_names: tuple[str, ...]
    segments: tuple[MorphPath, ...]
    segment: NDArray[np.int64]
    states: NDArray[np.float64]
    level: NDArray[np.int64]
    kinds: tuple[str, ...]
    cl: NDArray[np.float64]
    cm: NDArray[np.float64]
    target_cl: NDArray[np.float64]
    target_cm: NDArray[np.float64]

    @property
    def reached(self) -> NDArray[np.bool_]:
        """Whether each segment met its requirement."""
        return np.array([s.reached for s in self.segments], dtype=bool)

    @property
    def moves(self) -> NDArray[np.int64]:
        """Moves of each segment."""
        return np.array([s.moves for s in self.segments], dtype=np.int64)


def fly(
    controller: Controller | Sequence[Controller],
    schedule: Sequence[Mapping[str, float] | float],
    start: ArrayLike | Mapping[str, float] | None = None,
    *,
    search: bool = True,
    tolerance: float | Mapping[str, float] | None = None,
    learn: bool | None = None,
    prefer: str | Sequence[str | None] | None = None,
    reynolds: float | Sequence[float | None] | None = None,
    prefer_refine: bool = False,
    prefer_route: str = "any",
) -> Flight:
    """Fly a schedule of requirements: morph to each in turn from the previous end shape.

    Parameters
    ----------
    controller : Controller or sequence of Controller
        The controller, or one per segment (flight conditions: the goal set learned at each
        segment's incidence, with the same state axes); where it changes, the shape carries
        over and its coefficients are those of the new segment's controller.
    schedule : sequence of requirements
        ``[{"cl": 0.4}, {"cl": 0.7}, ...]`` (floats: values of the goal coefficient).
    start : shape, optional
        The first segment's start (default: the centre of D).
    search : bool
        As for :func:`control`.
    tolerance : float or mapping, optional
        As for :func:`control` (every segment).
    learn : bool, optional
        As for :func:`control`: a requirement no learned goal reaches is learned into the run
        (True), refused (False) or flown to the nearest shape (None).
    prefer : str or sequence, optional
        A preference for every segment, or one per segment (None: none), as for
        :func:`control` (the ``prefer`` column of a schedule).
    reynolds : float or sequence, optional
        The Reynolds number of ``"min-cd"``, for every segment or one per segment.
    prefer_refine : bool
        As for :func:`control`, for every segment with a preference.
    prefer_route : {"band", "any"}
        As for :func:`control`, for every segment with a preference.

    Returns
    -------
    Flight

    Raises
    ------
    ValueError
        For an empty schedule, or any bad requirement or start (checked before flying).
    """
    if len(schedule) == 0:
        raise ValueError("schedule must hold at least one requirement, got none")
    ctls = [controller] * len(schedule) if isinstance(controller, Controller) else list(controller)
    if len(ctls) != len(schedule):
        raise ValueError(f"give one controller per segment ({len(schedule)}), got {len(ctls)}")
    if any(c.state_names != ctls[0].state_names for c in ctls):
        raise ValueError("the controllers of a flight must share their state axes")
    reqs = [
        c.check_requirement(r if isinstance(r, Mapping) else {c.first: float(r)})
        for c, r in zip(ctls, schedule, strict=True)
    ]
    prefs = [prefer] * len(reqs) if prefer is None or isinstance(prefer, str) else list(prefer)
    if len(prefs) != len(reqs):
        raise ValueError(f"prefer must give one entry per segment ({len(reqs)}), got {len(prefs)}")
    res = (
        [reynolds] * len(reqs)
        if reynolds is None or isinstance(reynolds, (int, float))
        else list(reynolds)
    )
    if len(res) != len(reqs):
        raise ValueError(f"reynolds must give one entry per segment ({len(reqs)}), got {len(res)}")
    check_route(prefer_route)
    check_refine(prefer_refine, prefs, learn, ctls)
    tols = {id(c): c.tolerances(tolerance) for c in ctls}
    costs = {
        (id(c), k, r): c.preference_cost(k, r)
        for c, k, r in zip(ctls, prefs, res, strict=True)
        if k is not None
    }
    first = ctls[0]
    x = 0.5 * (first.lower + first.upper) if start is None else first.check_start(start)
    segments = []
    previous: Controller | None = None
    for ctl, req, pref, re in zip(ctls, reqs, prefs, res, strict=True):
        if ctl is not previous:  # a new flight condition: the same shape, its coefficients
            x = ctl.check_start(x)
            cl0, cm0 = (float(v[0]) for v in ctl.coefficients(x[None, :]))
        command = Command(x, cl0, cm0, req, tols[id(ctl)])
        cost = None if pref is None else costs[(id(ctl), pref, re)]
        seg = _segment(
            ctl,
            command,
            search=search,
            learn=learn,
            prefer=pref,
            cost=cost,
            refine=prefer_refine,
            route=prefer_route,
        )
        segments.append(seg)
        x, cl0, cm0 = seg.states[-1], float(seg.cl[-1]), float(seg.cm[-1])
        previous = ctl
    rows: list[tuple[int, int, int, str]] = []  # (segment, index in segment, level, kind)
    for k, seg in enumerate(segments):
        for i in range(0 if k == 0 else 1, seg.states.shape[0]):
            rows.append((k, i, int(seg.levels[i]), seg.kinds[i]))
    states = np.array([segments[k].states[i] for k, i, _, _ in rows])
    cl = np.array([segments[k].cl[i] for k, i, _, _ in rows])
    cm = np.array([segments[k].cm[i] for k, i, _, _ in rows])
    tcl = np.array([segments[k].requirement.get("cl", math.nan) for k, _, _, _ in rows])
    tcm = np.array([segments[k].requirement.get("cm", math.nan) for k, _, _, _ in rows])
    return Flight(
        state_names=first.state_names,
        segments=tuple(segments),
        segment=np.array([r[0] for r in rows], dtype=np.int64),
        states=states,
        level=np.array([r[2] for r in rows], dtype=np.int64),
        kinds=tuple(r[3] for r in rows),
        cl=cl,
        cm=cm,
        target_cl=tcl,
        target_cm=tcm,
    )
