"""A flight: a schedule of requirements flown one after another.

:func:`fly` morphs to each requirement of a schedule in turn, each segment starting where the
previous one ended (:func:`morphq.learn.control.morph.reach` per segment), and gives the
whole path as arrays (:class:`Flight`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq.learn.control.morph import Controller, MorphPath, reach
from morphq.learn.control.prefer import prefer_path

__all__ = ["Flight", "fly"]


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
        seg = reach(ctl, x, cl0, cm0, req, tols[id(ctl)], search=search, learn=learn)
        if pref is not None:
            seg = prefer_path(ctl, seg, pref, *costs[(id(ctl), pref, re)])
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
