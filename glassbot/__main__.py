"""`python -m glassbot` is the `glassbot` command."""

from glassbot.cli import main

raise SystemExit(main())
