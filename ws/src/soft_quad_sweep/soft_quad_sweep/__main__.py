"""``python -m soft_quad_sweep`` = the ``soft_quad_sweep`` console script."""
import sys

from .cli import main

sys.exit(main())
