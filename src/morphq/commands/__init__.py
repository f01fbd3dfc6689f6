"""Subcommands of the ``morphq`` command line, one module each (see :mod:`morphq.cli`)."""
