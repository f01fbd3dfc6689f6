"""``python -m morphq`` runs the command-line interface."""

from morphq.cli import main

raise SystemExit(main())
