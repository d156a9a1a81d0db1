"""python -m generator [--check] | python -m generator stats [--json] [--queries N]"""
import sys

from .cli import main

sys.exit(main(sys.argv[1:]))
