"""Loading a learned run into its controller, and learning a goal into a goal set on demand.

The controller itself lives in the learner (:mod:`morphq.learn.control`: the goal choice, the
hierarchy, the final search, :func:`~morphq.learn.control.flight.control`,
:func:`~morphq.learn.control.flight.fly`; the design is in docs/control.md). This module reads
a run directory into it: :class:`MorphController` is the
:class:`~morphq.learn.control.morph.Controller` of a run (one goal, ``morphq learn``, or a
goal set, ``morphq learn --goals``, :mod:`morphq.experiment.goalset`), with the run's
aerodynamic model to evaluate a shape and, for a goal set, :meth:`MorphController.learn_goal`:
a requirement no learned goal's controller reaches is learned with the set's configuration
and seed and recorded in its directory (:func:`morphq.experiment.goalset.add_goal`), the
coefficients already known at the set's nodes served without evaluation
(:class:`KnownCoefficients`). :func:`hierarchical_controller` builds the learner's own
:class:`~morphq.learn.controller.HierarchicalController` of a run, :func:`parse_start` reads
``--start``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq._validate import parse_finite
from morphq.aero.config import PARAMETERS
from morphq.airfoil.config import ExperimentConfig
from morphq.learn.control.goals import GoalPolicy, LazyGoals, Level
from morphq.learn.control.morph import CANDIDATES, Controller
from morphq.learn.qlearning import greedy_policy
from morphq.learn.records import ExperimentResult, LevelResult

__all__ = [
    "ALIASES",
    "KnownCoefficients",
    "MorphController",
    "check_level",
    "goal_policy",
    "hierarchical_controller",
    "parse_start",
]

#: Short names accepted for the state parameters in ``--start`` (besides the full names).
ALIASES: dict[str, str] = {
    "t": "thickness",
    "m": "camber",
    "p": "camber_pos",
    "alpha": "incidence",
    "a": "incidence",
    "aoa": "incidence",
}


def parse_start(text: str, state: Sequence[str], *, option: str = "--start") -> dict[str, float]:
    """Parse ``"t=12,m=1.0"`` into ``{"thickness": 12.0, "camber": 1.0}``.

    Every state axis of the run must be given, by its name (any run's own axes, a custom
    objective's too) or, for the airfoil's parameters, the aliases t, m, p, alpha.

    Raises
    ------
    ValueError
        For an unknown name, a parameter that is not a state axis of the run, a missing axis or
        a value that is not a finite number.
    """
    out: dict[str, float] = {}
    lowered = {a.lower(): a for a in state}
    for item in str(text).split(","):
        key, sep, raw = item.partition("=")
        key = key.strip().lower()
        if not sep or not key:
            raise ValueError(f"{option} takes NAME=VALUE items such as t=12,m=1.0, got {text!r}")
        name = lowered.get(key) or lowered.get(ALIASES.get(key, key))
        if name is None:
            full = ALIASES.get(key, key)
            why = (
                f"{full} is not a state axis of this run"
                if full in PARAMETERS
                else f"unknown parameter {key!r}"
            )
            short = [k for k, v in ALIASES.items() if v in state]
            raise ValueError(
                f"{option}: {why}; allowed: {', '.join(state)}"
                + (f" (or {', '.join(short)})" if short else "")
            )
        if name in out:
            raise ValueError(f"{option} gives {name} twice ({text!r}); give each axis once")
        out[name] = parse_finite(option, key, raw)
    missing = [a for a in state if a not in out]
    if missing:
        raise ValueError(f"{option} must give every state axis; missing: {', '.join(missing)}")
    return {a: out[a] for a in state}


def hierarchical_controller(
    run_dir: str | Path, goal: float | Mapping[str, float] | None = None
) -> Any:
    """The :class:`~morphq.learn.controller.HierarchicalController` of a run directory.

    Parameters
    ----------
    run_dir : str or Path
        A finished run directory (``morphq learn``), or a goal set's (``morphq learn --goals``).
    goal : float or mapping, optional
        For a goal set: the learned requirement whose controller to build (``0.45`` or
        ``{"cl": 0.45}``, matched to 1e-9). Not needed for a single goal's run.

    Raises
    ------
    FileNotFoundError, ValueError
        For a directory that is not a finished run, or a goal set without ``goal`` or whose
        goals do not include it (the message lists some of them).
    """
    from morphq.experiment.goalset_targets import GOAL_SET_KIND
    from morphq.experiment.results import load_result
    from morphq.experiment.store.layout import SUMMARY_NAME
    from morphq.experiment.store.read import read_summary
    from morphq.learn.controller import HierarchicalController

    run = Path(run_dir)
    summary = run / SUMMARY_NAME
    if summary.is_file():
        doc = read_summary(summary)
        if isinstance(doc, dict) and doc.get("kind") == GOAL_SET_KIND:
            from morphq.experiment.goalset_summary import read_goal_set

            doc = read_goal_set(run)[0]  # every entry cross-checked
            if goal is None:
                raise ValueError(
                    f"{str(run)!r} holds a goal set: pass goal= one of its "
                    f"{len(doc['goals'])} learned requirements"
                )
            want = dict(goal) if isinstance(goal, Mapping) else {doc["requirement"][0]: goal}
            for entry in doc["goals"]:
                req = entry["requirement"]
                if set(req) == set(want) and all(
                    abs(float(req[k]) - float(want[k])) <= 1e-9 for k in req
                ):
                    return HierarchicalController.from_run(load_result(run / str(entry["dir"])))
            shown = ", ".join(str(e["requirement"]) for e in doc["goals"][:5])
            raise ValueError(
                f"goal {want} was not learned in {str(run)!r} (learned: {shown}"
                f"{', ...' if len(doc['goals']) > 5 else ''})"
            )
    return HierarchicalController.from_run(load_result(run))


#: The fields of a :class:`~morphq.learn.control.goals.Level` taken as they are from the run's
#: level.
_LEVEL_FIELDS = ("nodes", "values", "neighbors", "q", "noted", "goal", "goal_range")


def check_level(lev: LevelResult, coeffs: dict[str, Any] | None, where: str, j: int) -> None:
    """Shapes and index ranges of one level's arrays, before any of them is followed."""
    n = lev.nodes.shape[0] if lev.nodes.ndim == 2 else -1
    ndim = lev.nodes.shape[1] if lev.nodes.ndim == 2 else -1
    nb = lev.neighbors
    ok = (
        n > 0
        and nb.shape == (n, 2 * ndim)
        and lev.q.shape == nb.shape
        and lev.noted.shape == nb.shape
        and lev.values.shape == (n,)
        and lev.goal.shape == (n,)
        and bool(np.all((nb >= -1) & (nb < n)))
        and bool(np.all(np.isfinite(lev.nodes)))
    )
    if ok and coeffs is not None:
        ok = coeffs["cl"].shape == (n,) and coeffs["cm"].shape == (n,)
    if not ok:
        raise ValueError(
            f"{where}: level {j + 1}'s arrays are inconsistent (shapes, or neighbour indices "
            f"outside [-1, n)); the run directory is damaged"
        )


def goal_policy(
    data: ExperimentResult[Any],
    coeffs: list[dict[str, NDArray[np.float64]]] | None,
    requirement: dict[str, float],
    *,
    where: str = "run",
) -> GoalPolicy:
    """One learned goal's controller from its run (an :class:`~morphq.learn.records.ExperimentResult`,
    :func:`morphq.experiment.results.load_result`) and the coefficients at its nodes (None:
    filled in later from the model), arrays checked."""
    config = data.config
    levels = []
    for j, lev in enumerate(data.levels):
        check_level(lev, None if coeffs is None else coeffs[j], where, j)
        cl = coeffs[j]["cl"] if coeffs is not None else np.zeros(0)
        cm = coeffs[j]["cm"] if coeffs is not None else np.zeros(0)
        levels.append(
            Level(
                **{name: getattr(lev, name) for name in _LEVEL_FIELDS},
                cl=cl,
                cm=cm,
                greedy=greedy_policy(np.ascontiguousarray(lev.q), np.ascontiguousarray(lev.noted)),
            )
        )
    ranges = config.goal_ranges()
    return GoalPolicy(
        requirement=requirement,
        levels=tuple(levels),
        target=float(config.goal.target),
        final_range=float(ranges[len(levels) - 1]),
        max_steps=tuple(config.level_learning(j).max_steps for j in range(1, len(levels) + 1)),
        lower=np.asarray(config.problem.lower, dtype=np.float64),
        upper=np.asarray(config.problem.upper, dtype=np.float64),
    )


def _goal_loader(goal_dir: Path, req: dict[str, float]) -> Any:
    """A function reading one goal of a goal set (its levels and node coefficients)."""

    def load() -> GoalPolicy:
        from morphq.experiment.goalset_targets import node_coefficients
        from morphq.experiment.results import load_result

        data = load_result(goal_dir)
        counts = [int(lev.nodes.shape[0]) for lev in data.levels]
        try:
            coeffs = node_coefficients(goal_dir, counts)
        except (OSError, KeyError, ValueError) as exc:
            raise ValueError(f"{str(goal_dir)!r}: unreadable coefficients.npz ({exc})") from None
        return goal_policy(data, coeffs, req, where=str(goal_dir))

    return load


class KnownCoefficients:
    """An aerodynamic model that first looks up the coefficients already known at a shape.

    Wraps the run's model (``coefficients(params) -> (.cl, .cm)``, ``evaluations``): the cl
    and cm stored in a goal set's ``coefficients.npz`` at the nodes of its goals are served
    without an evaluation, so a goal learned on demand evaluates only the shapes no learned
    goal has. ``evaluations`` counts the shapes the wrapped model evaluated through it.
    """

    def __init__(self, model: Any) -> None:
        self.model = model
        self._known: dict[tuple[float, ...], tuple[float, float]] = {}
        self.evaluations = 0

    @staticmethod
    def _key(row: Sequence[float]) -> tuple[float, ...]:
        return tuple(round(float(v), 9) + 0.0 for v in row)

    def remember(self, params: ArrayLike, cl: ArrayLike, cm: ArrayLike) -> None:
        """Record the coefficients at shapes ``params`` (n, 4)."""
        rows = np.atleast_2d(np.asarray(params, dtype=np.float64))
        for row, a, b in zip(rows.tolist(), np.ravel(cl), np.ravel(cm), strict=True):
            self._known.setdefault(self._key(row), (float(a), float(b)))

    @property
    def known(self) -> int:
        """Number of shapes whose coefficients are known."""
        return len(self._known)

    def coefficients(self, params: ArrayLike) -> Any:
        """cl and cm at shapes ``params`` (n, 4): known ones looked up, the rest evaluated."""
        from types import SimpleNamespace

        rows = np.atleast_2d(np.asarray(params, dtype=np.float64))
        keys = [self._key(r) for r in rows.tolist()]
        missing = [i for i, k in enumerate(keys) if k not in self._known]
        if missing:
            before = int(self.model.evaluations)
            c = self.model.coefficients(rows[missing])
            self.evaluations += int(self.model.evaluations) - before
            self.remember(rows[missing], c.cl, c.cm)
        cl = np.array([self._known[k][0] for k in keys], dtype=np.float64)
        cm = np.array([self._known[k][1] for k in keys], dtype=np.float64)
        return SimpleNamespace(cl=cl, cm=cm)


class MorphController(Controller):
    """What a run directory learned, ready to morph a shape to a requirement.

    Build it with :meth:`from_run`. The :class:`~morphq.learn.control.morph.Controller` of the
    run's goals (one for ``morphq learn``, many for ``morphq learn --goals``), with the run's
    aerodynamic model to evaluate a shape and, for a goal set, learning on demand into its
    directory.
    """

    def __init__(
        self,
        config: ExperimentConfig,
        goals: Sequence[GoalPolicy],
        *,
        path: Path | None = None,
        requirements: Sequence[Mapping[str, float]] | None = None,
    ) -> None:
        # a goal set's goals load on first use (LazyGoals): a flight reads only the few it
        # follows; `requirements` then gives what was learned without loading them
        super().__init__(
            config.problem.state,
            config.problem.lower,
            config.problem.upper,
            goals,
            first=config.goal.coefficient,
            weight=config.goal.second_weight,
            # the run's final goal range (summary.json's final_goal_range), whatever level
            # each learned goal stopped at
            tolerance=config.goal_ranges()[-1],
            requirements=requirements,
        )
        self.config = config
        self.path = path
        self._aero: Any = None
        self._known: KnownCoefficients | None = None
        self._objective: Any = None
        self.skipped: list[dict[str, float]] = []  # left out by --skip-unreachable
        self._reachable: Any = None
        # each goal's recorded refinement (summary.json's "refined"; {}: none), for
        # refined_goal
        self.refinements: list[dict[str, Any]] = [{} for _ in range(len(self.targets))]

    # ---------------------------------------------------------------- construction

    @classmethod
    def from_run(cls, run_dir: str | Path, *, objective: Any = None) -> MorphController:
        """Read a run directory (one goal, or a goal set) into a controller.

        Parameters
        ----------
        run_dir : str or Path
        objective : callable, optional
            For the run of a custom objective (:func:`morphq.learn.learn` on a
            :class:`~morphq.learn.config.LearnerConfig`, its own state axes):
            ``objective(points (n, N)) -> (n,)``, which evaluates a shape in place of the
            aerodynamic model (its value is the required coefficient, named
            ``goal.coefficient``). A run of ``morphq learn --objective pkg.module:function``
            records that path, and the function is imported from it; any other such run without
            ``objective`` is refused: nothing else can evaluate its start shape.

        Raises
        ------
        FileNotFoundError, ValueError
            If the directory is not a finished run (see :func:`morphq.experiment.results.load_result`),
            or a custom objective's run without ``objective``.
        """
        from morphq.experiment.goalset import condition_dir_name
        from morphq.experiment.goalset_summary import unfinished
        from morphq.experiment.goalset_targets import CONDITIONS_KIND, GOAL_SET_KIND
        from morphq.experiment.results import load_result
        from morphq.experiment.store.layout import SUMMARY_NAME
        from morphq.experiment.store.read import read_summary

        run = Path(run_dir)
        if not run.is_dir():
            from morphq._output import not_found

            raise FileNotFoundError(f"run directory {str(run)!r} {not_found(run)}")
        summary_path = run / SUMMARY_NAME
        kind = None
        if summary_path.is_file():
            doc = read_summary(summary_path)
            kind = doc.get("kind") if isinstance(doc, dict) else None
        else:
            why = unfinished(run)  # an interrupted goal set or --alpha run: how to finish it
            if why is not None:
                raise FileNotFoundError(why)
        if kind == CONDITIONS_KIND:
            raise ValueError(
                f"{str(run)!r} holds goal sets at several incidences (morphq learn --alpha): "
                f"give one of them, {str(run / condition_dir_name(0.0))[:-1]}<alpha>, or fly "
                "it with morphq fly (an alpha column)"
            )
        if kind == GOAL_SET_KIND:
            from morphq.experiment.goalset_summary import read_goal_set

            summary, config, reqs = read_goal_set(run)  # every entry cross-checked
            loaders = []
            for entry, req in zip(summary["goals"], reqs, strict=True):
                loaders.append(_goal_loader(run / str(entry["dir"]), req))
            if not loaders:
                raise ValueError(f"{str(summary_path)!r} lists no goal")
            ctl = cls(config, LazyGoals(loaders), path=run, requirements=reqs)
            ctl.skipped, ctl._reachable = summary["skipped"], summary.get("reachable")
            ctl.refinements = [dict(e.get("refined") or {}) for e in summary["goals"]]
            return ctl
        data = load_result(run)
        own_axes = [a for a in data.config.problem.state if a not in PARAMETERS]
        recorded = str(getattr(data.config, "objective", "") or "")
        if own_axes and objective is None and recorded:
            from morphq.learn.objective import load_objective

            objective = load_objective(recorded)  # morphq learn --objective: its import path
        if own_axes and objective is None:
            raise ValueError(
                f"{str(run)!r} is a custom objective's run (state axes "
                f"{', '.join(data.config.problem.state)}): its controller needs the objective "
                "to evaluate a shape, MorphController.from_run(run, objective=f) in Python, or "
                "learn it with morphq learn --objective pkg.module:function, which records it"
            )
        ctl = cls(
            data.config,
            [goal_policy(data, None, data.config.goal.requirement, where=str(run))],
            path=run,
        )
        ctl._objective = objective
        ctl._fill_coefficients()
        return ctl

    def check_requirement(self, requirement: Mapping[str, float]) -> dict[str, float]:
        """:meth:`Controller.check_requirement`, refusing a goal ``--skip-unreachable`` left out
        of the set as that (:func:`~morphq.experiment.goalset_summary.refuse_skipped`)."""
        from morphq.experiment.goalset_summary import refuse_skipped

        req = {str(k): float(v) for k, v in requirement.items()}
        refuse_skipped(self.skipped, req, self.tolerance, self._reachable)
        return super().check_requirement(requirement)

    def _model(self) -> Any:
        if self._aero is None:
            from morphq.aero.model import make_model

            self._aero = make_model(self.config.aero)
        return self._aero

    def _fill_coefficients(self) -> None:
        """cl and cm at the nodes of a run that did not store them (one goal's run)."""
        for g in self.goals:
            levels = []
            for lev in g.levels:
                if lev.cl.size == lev.values.size:
                    levels.append(lev)
                    continue
                c = self.coefficients(lev.nodes)
                levels.append(dataclasses.replace(lev, cl=c[0], cm=c[1]))
            g.levels = tuple(levels)

    def coefficients(self, states: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """cl and cm of shapes (m, N) from the run's aerodynamic model (``[aero]``), or the
        objective's value (and zeros) for a custom objective's run."""
        from morphq.airfoil.problem import full_parameters

        x = np.atleast_2d(np.asarray(states, dtype=np.float64))
        if self._objective is not None:  # a custom objective's run: its value, no cm
            v = np.asarray(self._objective(x), dtype=np.float64).reshape(-1)
            return v, np.zeros_like(v)
        c = self._model().coefficients(full_parameters(x, self.config.problem))
        return np.asarray(c.cl), np.asarray(c.cm)

    def preference_cost(self, prefer: str, reynolds: float | None = None) -> tuple[Any, str]:
        """The cost of a preference; ``"min-cd"``: the drag of the run's own model where it is
        viscous, otherwise NeuralFoil's at ``reynolds`` (named in the second item).

        Raises
        ------
        ValueError
            For ``"min-cd"`` on an inviscid run without ``reynolds``, or a ``reynolds`` other
            than a viscous run's own.
        """
        if prefer != "min-cd":
            return super().preference_cost(prefer, reynolds)
        from morphq.aero.model import make_model
        from morphq.airfoil.problem import full_parameters

        aero = self.config.aero
        if aero.viscous:
            if reynolds is not None and float(reynolds) != float(aero.reynolds):
                raise ValueError(
                    f"--re {reynolds:g}: this run's {aero.model} model is viscous at Re "
                    f"{aero.reynolds:g}; its drag is at that Reynolds number (omit --re)"
                )
            model, name = self._model(), f"the run's {aero.model} model at Re {aero.reynolds:g}"
        else:
            if reynolds is None or not (float(reynolds) > 0):
                raise ValueError(
                    f"prefer = min-cd: this run's {aero.model} model is inviscid (no drag); "
                    "give a Reynolds number > 0 (--re 1e6) for NeuralFoil's drag"
                )
            cfg = dataclasses.replace(aero, model="neuralfoil", reynolds=float(reynolds))
            model, name = make_model(cfg), f"NeuralFoil at Re {float(reynolds):g}"

        def cost(states: Any, cl: Any, cm: Any) -> Any:
            c = model.coefficients(full_parameters(np.atleast_2d(states), self.config.problem))
            return np.asarray(c.cd, dtype=np.float64)

        return cost, name

    def learn_goal(
        self,
        requirement: Mapping[str, float],
        tolerances: Mapping[str, float] | None = None,
        *,
        refined: dict[str, Any] | None = None,
    ) -> dict[str, Any]:
        """Learn ``requirement`` into this goal set's run directory and follow it from now on.

        The level-1 nodes and every node of the nearest learned goals are known already
        (:class:`KnownCoefficients`), so the goal evaluates only the shapes none of them has
        (:func:`morphq.experiment.goalset.add_goal`, which records it in the directory). Where
        the stated ``tolerances`` are tighter than the set's goal region
        (:meth:`refinement`), the goal is learned at a region that honours them; ``refined``
        gives the refinement instead (:meth:`refined_goal`: more nodes along the band).

        Returns
        -------
        dict
            The new goal's summary entry (``aero_evaluations``, ``wall_time_s``, ``refined``
            where refined, ...).

        Raises
        ------
        ValueError
            For a run that is not a goal set, a directory in use or not writable, or a
            requirement the box cannot meet.
        """
        from morphq.airfoil.problem import full_parameters
        from morphq.experiment.goalset import add_goal

        if not self.goal_set or self.path is None:
            raise ValueError("only a goal set (morphq learn --goals) can learn a goal on demand")
        if self._known is None:
            self._known = KnownCoefficients(self._model())
        for i in self.candidate_goals(requirement, 2 * CANDIDATES):
            for lev in self.goals[i].levels:
                params = full_parameters(lev.nodes, self.config.problem)
                self._known.remember(params, lev.cl, lev.cm)
        if refined is None:
            refined = self.refinement(self.tolerances(tolerances))
        entry = add_goal(self.path, dict(requirement), aero=self._known, refined=refined)
        req = {k: float(entry["requirement"][k]) for k in self.names}
        self.add_goal(_goal_loader(self.path / str(entry["dir"]), req), req)
        self.refinements.append(dict(entry.get("refined") or {}))
        return entry

    def refined_goal(
        self, requirement: Mapping[str, float], tolerances: Mapping[str, float]
    ) -> tuple[int, dict[str, Any] | None]:
        """A goal with more nodes along the band of ``requirement``, learned into the run
        where none exists yet (``morphq control --prefer-refine``).

        A goal of the set whose recorded refinement has ``finer_nodes`` (learned here, or on
        demand at a tighter region that stopped short) and whose requirement lies within
        ``tolerances`` of this one on every coefficient is reused; else the requirement is
        learned (:meth:`learn_goal`) at the region its tolerances ask (:meth:`refinement`)
        with :data:`~morphq.experiment.goalset.FINER_NODES` times the nodes on every level
        after the first, and recorded like any goal learned on demand, so that the next
        command near it reuses it. A requirement the set already holds unrefined (a set
        cannot repeat one) is learned at its first coefficient plus a thousandth of its
        tolerance.

        Returns
        -------
        (int, dict or None)
            The goal's index, and its summary entry if it was learned now.

        Raises
        ------
        ValueError
            For a run that is not a goal set, or a directory in use or not writable.
        """
        from morphq.experiment.goalset import FINER_NODES

        tol = self.tolerances(tolerances)
        want = np.array([float(requirement[k]) for k in self.names])
        limit = np.array([tol[k] for k in self.names])
        for i in self.candidate_goals(requirement, len(self.targets)):  # nearest first
            if self.refinements[i].get("finer_nodes") and bool(
                np.all(np.abs(self.targets[i] - want) <= limit)
            ):
                return i, None
        req = {k: float(requirement[k]) for k in self.names}
        if self.learned(req):
            req[self.names[0]] += 1e-3 * tol[self.names[0]]
        refined = {**(self.refinement(tol) or {}), "finer_nodes": FINER_NODES}
        entry = self.learn_goal(req, tol, refined=refined)
        return len(self.targets) - 1, entry

    def refinement(self, tolerances: Mapping[str, float]) -> dict[str, Any] | None:
        """What a goal learned on demand at ``tolerances`` changes of the set's configuration
        (:func:`morphq.experiment.goalset_targets.goal_config`), or None: a goal region that
        lies within every stated tolerance.

        The learner's final goal region, ``sqrt((c1 - g1)**2 + (w (c2 - g2))**2) <= gr_M``,
        holds the first coefficient within ``gr_M`` and the second within ``gr_M / w``. A
        tolerance on the first tighter than ``gr_M`` scales ``goal.initial_range`` (so every
        level's range) by ``tol / gr_M``; one on the second tighter than ``gr_M / w`` (cm
        +-0.002 where w = 0.25 and gr_M = 0.002 allow 0.008) raises the goal's weight to
        ``gr_M / tol``. Tolerances the set's region already honours (the default, the run's
        final goal range on a cl set) change nothing.

        Examples
        --------
        >>> ctl = MorphController.from_run("runs/trim4d")  # doctest: +SKIP
        >>> ctl.refinement({"cl": 0.002, "cm": 0.002})  # doctest: +SKIP
        {'second_weight': 1.0}
        """
        goal = self.config.goal
        gr = float(self.config.goal_ranges()[-1])
        out: dict[str, Any] = {}
        first = min(gr, float(tolerances[self.names[0]]))
        if first < gr * (1 - 1e-9):
            out["initial_range"] = float(goal.initial_range) * first / gr
        if len(self.names) > 1:
            weight = first / float(tolerances[self.names[1]])
            if weight > self.weight * (1 + 1e-9):
                out["second_weight"] = weight
        return out or None
