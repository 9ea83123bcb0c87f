"""Shared bits of the sweep tests (imported as ``from sweep_helpers import ...``
after the test adds its folder to sys.path; kept tiny on purpose)."""
import os
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
EXE = REPO / "ws" / "install" / "soft_quad_sweep" / "lib" / "soft_quad_sweep" / "soft_quad_sweep"

#: Short real trials: enough to start trotting, cheap enough for CI.
DURATION = "1.0"

#: A tiny grid around the paper's best trot, plus two points whose heel path
#: leaves the limb's workspace (rho = 10 cm with x_d = 10-11 cm: the stance
#: heel is 0.18-0.19 m away, beyond the 0.174 m reach of a 24 cm limb) ->
#: IK failures, as the paper's at the top of Table IV.
SMALL_AXES = ["rho=0.06,0.10", "x_d=0.10,0.11"]
SMALL_FIXED = ["D=0.2", "f=0.8", "delta_t=0.42"]


def sweep_cmd(*args):
    """The installed console script if built, else ``python -m soft_quad_sweep``."""
    if EXE.exists():
        return [str(EXE), *map(str, args)]
    return [sys.executable, "-m", "soft_quad_sweep", *map(str, args)]


def grid_args(axes=SMALL_AXES, fixed=SMALL_FIXED):
    out = []
    for a in axes:
        out += ["--axis", a]
    for f in fixed:
        out += ["--fixed", f]
    return out


def env():
    e = dict(os.environ)
    e["PYTHONUNBUFFERED"] = "1"
    return e
