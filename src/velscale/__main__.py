"""``python -m velscale`` runs the command-line interface."""

from velscale.cli import main

raise SystemExit(main())
