"""The controller of a learned goal set: morph a shape to any requirement, fly a schedule.

- :mod:`morphq.learn.control.goals`: one learned goal's levels and greedy actions
  (:class:`~morphq.learn.control.goals.GoalPolicy`);
- :mod:`morphq.learn.control.morph`: the controller of a set of learned goals
  (:class:`~morphq.learn.control.morph.Controller`): the goal choice, the walk down the
  hierarchy, the final search, learning on demand (:func:`~morphq.learn.control.morph.reach`);
- :mod:`morphq.learn.control.prefer`: a preference among the shapes that meet a requirement;
- :mod:`morphq.learn.control.flight`: commanding it, one requirement
  (:func:`~morphq.learn.control.flight.control`) or a schedule flown one after another
  (:func:`~morphq.learn.control.flight.fly`).

Nothing here reads a run directory or evaluates a shape: ``morphq.experiment.control`` loads
a run into a controller and gives it the aerodynamic model (docs/control.md).
"""
