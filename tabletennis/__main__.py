"""`python -m tabletennis`: the `tabletennis` command (cli.py)."""

import sys

from tabletennis.cli import main

sys.exit(main())
