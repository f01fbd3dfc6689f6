"""``python -m morphq`` runs the command-line interface."""

import sys

try:
    from morphq.cli import main
except KeyboardInterrupt:  # Ctrl-C while the package imports
    sys.stderr.write("morphq: interrupted\n")
    raise SystemExit(130) from None

raise SystemExit(main())
