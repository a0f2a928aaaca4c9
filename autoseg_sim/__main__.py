"""``python -m autoseg_sim``: the ``autoseg-sim`` command line."""
import sys

from .cli import main

sys.exit(main())
