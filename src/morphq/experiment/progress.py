"""Observers of a learning run: a live progress display, and checkpointing at every pause.

:func:`morphq.airfoil.problem.run_experiment` calls an observer's ``level_started``, ``paused`` and
``level_finished`` methods (the Observer protocol of ``notes/LEARN_API.md``). The classes here
implement it for the command line:

- :class:`ProgressDisplay` draws a live tqdm bar per level on stderr (episodes used of the
  level's budget, with the greedy success rate and the policy change delta_pi at the last pause)
  when stderr is a terminal, and one plain line per level otherwise (logs, pipes);
- :class:`CheckpointObserver` saves the learning state atomically at every pause through a
  :class:`~morphq.experiment.store.write.RunWriter`, and each finished level's arrays, so an interrupted run loses
  at most the work since its last pause;
- :class:`ObserverGroup` forwards every call to several observers in order;
- :class:`SetProgress` counts the finished runs of a set (the goals of a goal set, the seeds
  of a study) and prints a line for each.

They hold no numerics and never change the learning: a run gives the same result with or without
them.
"""

from __future__ import annotations

import math
import os
import shutil
import sys
import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, TextIO

from morphq.airfoil.config import ExperimentConfig
from morphq.experiment.store.write import RunWriter

if TYPE_CHECKING:  # pragma: no cover
    from morphq.learn.records import LevelResult, PauseRecord, RunState

__all__ = [
    "PAUSE_DELAY_ENV",
    "CheckpointObserver",
    "NullObserver",
    "ObserverGroup",
    "ProgressDisplay",
    "SetProgress",
]

#: Environment variable: seconds to sleep after each checkpoint (a testing aid that makes a run
#: slow enough to be interrupted between pauses; it does not change any result).
PAUSE_DELAY_ENV = "MORPHQ_DEBUG_PAUSE_DELAY"


class NullObserver:
    """An observer that does nothing (the base of the ones below)."""

    def level_started(self, level: int, nodes: int, budget: int, goal_range: float) -> None:
        """A level begins: ``nodes`` nodes, an episode budget ``budget``, goal range."""

    def paused(self, state: RunState, record: PauseRecord) -> None:
        """Learning paused after ``record.episode`` episodes; ``state`` can resume from here."""

    def level_finished(self, result: LevelResult) -> None:
        """A level stopped; ``result`` is its LevelResult."""


class ObserverGroup(NullObserver):
    """Forward every call to each of ``observers``, in order."""

    def __init__(self, observers: Sequence[Any]) -> None:
        self.observers = tuple(observers)

    def level_started(self, level: int, nodes: int, budget: int, goal_range: float) -> None:
        """Forward to every observer."""
        for obs in self.observers:
            obs.level_started(level, nodes, budget, goal_range)

    def paused(self, state: RunState, record: PauseRecord) -> None:
        """Forward to every observer."""
        for obs in self.observers:
            obs.paused(state, record)

    def level_finished(self, result: LevelResult) -> None:
        """Forward to every observer."""
        for obs in self.observers:
            obs.level_finished(result)

    def refined(self, record: Any, before: float) -> None:
        """Forward to every observer that has the method."""
        for obs in self.observers:
            fn = getattr(obs, "refined", None)
            if fn is not None:
                fn(record, before)


def _pct(x: float, digits: int = 1) -> str:
    return "-" if not math.isfinite(x) else f"{100 * x:.{digits}f}%"


class ProgressDisplay(NullObserver):
    """Show a run's progress on ``stream`` (stderr by default).

    Parameters
    ----------
    config : ExperimentConfig
        The run's configuration (for the number of levels and the episode budget).
    stream : text file or None
        Where to draw; ``sys.stderr`` by default.
    live : bool or None
        Draw live tqdm bars (True), one line per level start and end (False), or decide by
        whether ``stream`` is a terminal (None).
    """

    def __init__(
        self,
        config: ExperimentConfig,
        stream: TextIO | None = None,
        live: bool | None = None,
    ) -> None:
        self.config = config
        self.stream = sys.stderr if stream is None else stream
        if live is None:
            isatty = getattr(self.stream, "isatty", None)
            live = bool(isatty and isatty())
        self.live = live
        self.bar: Any = None
        self.level = 0

    def _desc(self, level: int, nodes: int | None, goal_range: float) -> str:
        m = self.config.multiresolution.levels
        size = f", {nodes} nodes" if nodes is not None else ""
        return f"level {level}/{m}{size}, gr {goal_range:g}"

    def _open(self, level: int, nodes: int | None, budget: int, goal_range: float) -> None:
        self.close()
        self.level = level
        if self.live:
            from tqdm import tqdm

            # a pty reporting a 0 x 0 size would make tqdm hide the bar: fall back to 100 x 24
            size = shutil.get_terminal_size((100, 24))
            self.bar = tqdm(
                total=budget,
                desc=self._desc(level, nodes, goal_range),
                unit="ep",
                file=self.stream,
                leave=True,
                ncols=max(size.columns, 60),
                bar_format="{desc} {bar:10} {n_fmt}/{total_fmt}{postfix}",
                nrows=max(size.lines, 3),
                mininterval=0.1,
            )
        else:
            print(
                f"{self._desc(level, nodes, goal_range)}: learning (budget {budget} episodes)",
                file=self.stream,
                flush=True,
            )

    def level_started(self, level: int, nodes: int, budget: int, goal_range: float) -> None:
        """Open the level's bar."""
        self._open(level, nodes, budget, goal_range)

    def paused(self, state: RunState, record: PauseRecord) -> None:
        """Advance the bar to the pause's episode and show its success and delta_pi."""
        if int(record.level) != self.level:  # resumed mid-level: no level_started was seen
            level = int(record.level)
            goal_range = self.config.goal_ranges()[level - 1]
            self._open(level, None, self.config.level_learning(level).episodes, goal_range)
        if self.bar is not None:
            self.bar.update(max(0, int(record.episode) - self.bar.n))
            self.bar.set_postfix_str(
                f"success {_pct(float(record.success))}, δπ {_pct(float(record.policy_change), 2)}",
                refresh=False,
            )

    def level_finished(self, result: LevelResult) -> None:
        """Complete the level's bar with its final figures and stop reason."""
        success = _pct(float(result.success))
        change = _pct(float(result.policy_change), 2)  # 4.99 % passes, 5.00 % does not
        text = f"success {success}, delta_pi {change}, {result.stop_reason}"
        if self.bar is not None:
            self.bar.update(max(0, int(result.episodes) - self.bar.n))
            self.bar.set_postfix_str(
                f"success {success}, δπ {change}, {result.stop_reason}", refresh=True
            )
            self.close()
        else:
            nodes = int(result.nodes.shape[0])
            desc = self._desc(int(result.level), nodes, float(result.goal_range))
            print(f"{desc}: {int(result.episodes)} episodes, {text}", file=self.stream, flush=True)
        self.level = 0

    def refined(self, record: Any, before: float) -> None:
        """One line per level refined in a round of failure-driven refinement."""
        self.close()
        reasons = sorted(set(record.reasons))
        print(
            f"refine round {record.round}: exact end-to-end {_pct(before, 2)}; level "
            f"{record.level} +{len(record.points)} nodes ({', '.join(reasons)}), "
            f"{record.episodes} episodes, level success {_pct(record.level_success, 2)}"
            + (
                f", the optimal policy misses {record.optimum_misses} nodes"
                if record.optimum_misses
                else ""
            ),
            file=self.stream,
            flush=True,
        )

    def close(self) -> None:
        """Close an open bar (call on interruption so the terminal line is left clean)."""
        if self.bar is not None:
            self.bar.close()
            self.bar = None


class CheckpointObserver(NullObserver):
    """Checkpoint the run at every pause; write each finished level's arrays and the history.

    Parameters
    ----------
    writer : RunWriter
        The run directory's writer (it creates the directory at the first pause).
    records : sequence of dict
        Pauses already recorded (from the checkpoint, when resuming).
    level_episodes : dict of int to int
        Episodes of the levels already finished (from the checkpoint, when resuming).

    Notes
    -----
    Each file is written atomically. history.csv is rewritten when a level finishes (not at every
    pause, which would double the cost of a pause; the checkpoint holds every pause record), and
    every file is rewritten from the final result when the run finishes. If the environment
    variable ``MORPHQ_DEBUG_PAUSE_DELAY`` holds a number of seconds, each checkpoint is followed
    by that sleep (a testing aid only).
    """

    def __init__(
        self,
        writer: RunWriter,
        records: Sequence[Any] = (),
        level_episodes: dict[int, int] | None = None,
    ) -> None:
        self.writer = writer
        self.records: list[Any] = list(records)
        self.level_episodes: dict[int, int] = dict(level_episodes or {})
        self.checkpoints = 0
        delay = os.environ.get(PAUSE_DELAY_ENV, "")
        try:
            self.delay = max(0.0, float(delay)) if delay else 0.0
        except ValueError:
            self.delay = 0.0

    def paused(self, state: RunState, record: PauseRecord) -> None:
        """Save ``state`` with every pause so far."""
        self.records.append(record)
        self.writer.checkpoint(state, self.records, self.level_episodes)
        self.checkpoints += 1
        if self.delay:
            time.sleep(self.delay)

    def level_finished(self, result: LevelResult) -> None:
        """Write the level's arrays (level_<j>.npz) and history.csv so far."""
        self.level_episodes[int(result.level)] = int(result.episodes)
        self.writer.level(result, self.records, self.level_episodes)


class SetProgress:
    """A line per finished run of a set on ``stream``: ``[k/n] <describe(key, entry)>``.

    Call it as the set's ``on_done(key, entry)`` (a goal's index and summary entry, a study's
    seed and summary). It counts every call in :attr:`done` and prints nothing when ``quiet``;
    ``n`` grows to :attr:`done` when the set holds more runs than it was told (goals learned
    on demand).

    Parameters
    ----------
    total : int
        The runs the set holds.
    describe : callable
        ``describe(key, entry)``: the line's text after ``[k/n] ``.
    quiet : bool
        Count only.
    stream : text file or None
        Where to print; ``sys.stderr`` (looked up at each line) by default.
    """

    def __init__(
        self,
        total: int,
        describe: Callable[[Any, Any], str],
        *,
        quiet: bool = False,
        stream: TextIO | None = None,
    ) -> None:
        self.total = total
        self.describe = describe
        self.quiet = quiet
        self.stream = stream
        self.done = 0

    def __call__(self, key: Any, entry: Any) -> None:
        """Count a finished run and print its line."""
        self.done += 1
        if not self.quiet:
            print(
                f"[{self.done}/{max(self.total, self.done)}] {self.describe(key, entry)}",
                file=sys.stderr if self.stream is None else self.stream,
                flush=True,
            )
