"""The paper's problem: an airfoil morphed to a goal coefficient, learnt by :mod:`morphq.learn`.

- :mod:`morphq.airfoil.config`: the experiment's configuration (``ExperimentConfig``);
- :mod:`morphq.airfoil.problem`: the objective built from the aerodynamic model and
  :func:`~morphq.airfoil.problem.run_experiment`, the paper's front door (also
  ``morphq.run_experiment``).

Nothing is imported here, so that loading a configuration does not load the learner.
"""
