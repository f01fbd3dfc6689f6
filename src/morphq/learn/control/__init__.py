"""The controller of a learned goal set: morph a shape to any requirement, fly a schedule.

- :mod:`morphq.learn.control.goals`: one learned goal's levels and greedy actions
  (:class:`~morphq.learn.control.goals.GoalPolicy`);
- :mod:`morphq.learn.control.morph`: the controller of a set of learned goals
  (:class:`~morphq.learn.control.morph.Controller`): the goal choice, the walk down the
  hierarchy, the final search, and :func:`~morphq.learn.control.morph.control`;
- :mod:`morphq.learn.control.flight`: a schedule of requirements flown one after another.

Nothing here reads a run directory or evaluates a shape: ``morphq.experiment.control`` loads
a run into a controller and gives it the aerodynamic model (docs/control.md).
"""
