"""``python -m soft_quad_analysis ...``: the analysis CLI (see cli.py)."""
import sys

from .cli import main

sys.exit(main())
