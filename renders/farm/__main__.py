"""``python -m renders.farm``: the farm's command line (renders/farm/cli.py)."""
import sys

from renders.farm.cli import main

sys.exit(main())
