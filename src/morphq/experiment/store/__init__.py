"""The run store: every run-like directory morphq writes or reads goes through these modules.

- every file, this store's and any command's, is written through :mod:`morphq._output`
  (atomic, never over a device, FIFO, directory or symbolic link, its format checked before
  the work, CSV cells neutralised), below every layer so that ``aero`` writes through it too;
- :mod:`~morphq.experiment.store.lock`: a directory claimed by one process;
- :mod:`~morphq.experiment.store.layout`: the file names and the results as plain data;
- :mod:`~morphq.experiment.store.write`: a learning run's directory written (staged, renamed);
- :mod:`~morphq.experiment.store.checkpoint`: ``checkpoint.npz``, saved and checked;
- :mod:`~morphq.experiment.store.npz`: NumPy archives read with every header checked first;
- :mod:`~morphq.experiment.store.read`: a run read back, checked against its configuration.
"""
