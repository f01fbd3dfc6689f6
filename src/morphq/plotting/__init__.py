"""Figures of morphq, one module per figure of the paper (all return Matplotlib Figures).

- :mod:`~morphq.plotting.nodes`: Fig. 1 (point generators) and Fig. 2 (directional neighbours);
- :mod:`~morphq.plotting.refinement`: Fig. 3 (one multiresolution refinement);
- :mod:`~morphq.plotting.learning`: Fig. 5 (success per level, nodes by level);
- :mod:`~morphq.plotting.values`: Fig. 6 (value function and greedy policy);
- :mod:`~morphq.plotting.coefficient`: the goal's coefficient over the domain;
- :mod:`~morphq.plotting.study`: figures across the seeds of a study;
- :mod:`~morphq.plotting.aero`: an analysed airfoil section;
- :mod:`~morphq.plotting.figures`: every figure of a run, by file stem;
- :mod:`~morphq.plotting.report`: the self-contained HTML report.

Run data are read only through :func:`morphq.plotting.source.as_run`.
"""
