"""What a gait did: trot, crawl, fell, stalled, slipping -- measured, not commanded (ROS-free, numpy).

The paper calls a gait "stable" (Table V, Sec. IV-C) when the model *trots*:
"diagonal pairs of limbs touch the ground alternately, which contributes to
dynamic stability" with "a brief moment when all four limbs may
simultaneously contact the ground" (Sec. IV); low x_d "prompts a transition
from trotting to crawling" and low f fails "for lack of forward momentum".
This module turns that into a classification of one run from measured
quantities only, so that a sweep (or a sweep of teleop levers) can tell a
trot from a crawl, a fall, a gait that goes nowhere and one that slides.

Two steps:

1. :func:`support_measures` -- from the per-sample foot contacts (FR, FL, BL,
   BR) and the body-on-ground flag of a run: the fraction of the time with
   no foot, one foot, a diagonal pair only (FR+BL or FL+BR), another pair
   (front, back, left or right), three and four feet on the floor; the
   fraction with the body on the floor; how often the diagonal support
   changes from one pair to the other per gait cycle; and the heel slip per
   limb and cycle. Measured after the start blend (``skip_s``).
2. :func:`classify` -- a label from those quantities and the run measures of
   :mod:`soft_quad_core.measures`, with the thresholds of
   :class:`Thresholds`. The labels, tested in this order (the first that
   holds wins):

   ``not_run``   the trial did not run (invalid parameters, IK failure,
                 numerical blow-up): outcome not in {ok, fell};
   ``fell``      the simulator's fall criterion (tilt or body height);
   ``stalled``   net speed along the initial heading below ``min_net_speed_mps``
                 (no net progress; going backwards counts here);
   ``slipping``  heel slip per limb and cycle above ``max_slip_ratio`` times
                 the ground spread s = 2 rho sin(pi D) (eq. 17): the heels
                 slide instead of pushing;
   ``crawl``     crawl or drag: the body on the floor, or three or more feet
                 down, for more than ``max_drag_fraction`` of the time;
   ``trot``      diagonal pairs alternate (the diagonal-only support covers
                 at least ``min_diagonal_fraction`` of the time, and changes
                 pair at least ``min_alternations_per_cycle`` times per cycle),
                 flight (no foot down) at most ``max_flight_fraction``, |roll|
                 and |pitch| at most ``max_tilt_rad``;
   ``irregular`` upright and advancing, but none of the above (a bound, a
                 pronk, a pace, a gait that tips its body).

   Each label comes with the reasons that decided it.

Every threshold is a field of :class:`Thresholds` and can be changed by the
caller. The defaults, and why each has its value (the distribution of each
quantity over the Table IV grid is in ``docs/sweep_table_iv/report.md``,
shown before the thresholds are applied, with the number of trials each
threshold alone rejects):

* ``min_net_speed_mps`` = 1 cm/s: 10 cm, a third of a body length, in the
  10 s of a Table IV trial; less is "no net progress".
* ``max_slip_ratio`` = 1: the heels slide, per limb and cycle, as far as the
  stance chord they push the body by -- on average they do not grip. The
  heel point is the tip of the last disc; a limb that rolls on its tip moves
  that point while it touches, so the measured slip bounds the true sliding
  from above, and a bound below 1 would count rolling as slipping. Over the
  grid the ratio has its mode between 0.25 and 0.5 and a long tail (the
  smallest strides, D = 0.1, and the slowest f slide most).
* ``max_drag_fraction`` = 0.5: "on the ground for most of the cycle" is more
  than half of it. Over the grid the drag fraction is bimodal, one mode at
  0.8-0.9 (three or four feet down nearly all the time), the other spread
  over 0.1-0.7.
* ``min_diagonal_fraction`` = 0.3 and ``min_alternations_per_cycle`` = 1.5:
  a trot stands on one diagonal pair, then the other: twice per cycle, and
  for a sizeable part of it. Every trial that ran changes diagonal pair
  at least 1.68 times per cycle, so the alternation bound decides nothing
  on this grid; the diagonal fraction does.
* ``max_flight_fraction`` = 0.2: the paper's trot has "a brief moment when
  all four limbs may simultaneously contact the ground" and no flight
  phase; most trials never leave the ground, a tail hops for up to 40 % of
  the time.
* ``max_tilt_rad`` = 30 deg: half the simulator's fall tilt (60 deg).
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields

import numpy as np

__all__ = ["SUPPORT_KEYS", "LABELS", "Thresholds", "support_measures", "Classification", "classify"]

#: Quantities :func:`support_measures` returns (fractions of the measured time unless named otherwise).
SUPPORT_KEYS = ("flight_fraction", "single_foot_fraction", "diagonal_fraction", "other_pair_fraction",
                "three_feet_fraction", "four_feet_fraction", "body_ground_fraction", "drag_fraction",
                "diagonal_alternations_per_cycle", "heel_slip_per_cycle_m", "slip_ratio")

#: Every label :func:`classify` gives, in the order it tests them.
LABELS = ("not_run", "fell", "stalled", "slipping", "crawl", "trot", "irregular")

# FR, FL, BL, BR
_DIAG_A = np.array([True, False, True, False])   # FR + BL
_DIAG_B = np.array([False, True, False, True])   # FL + BR


@dataclass(frozen=True)
class Thresholds:
    """The bounds of :func:`classify` (SI units; fractions of the measured time)."""
    min_net_speed_mps: float = 0.01          # below: stalled
    max_slip_ratio: float = 1.0              # heel slip per limb and cycle / ground spread; above: slipping
    max_drag_fraction: float = 0.5           # body down or >= 3 feet down for longer: crawl
    min_diagonal_fraction: float = 0.3       # diagonal-pair-only support at least this long: trot
    min_alternations_per_cycle: float = 1.5  # a trot changes diagonal pair twice per cycle
    max_flight_fraction: float = 0.2         # no foot down at most this long in a trot
    max_tilt_rad: float = math.radians(30.0)  # |roll|, |pitch| of a trot

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: Mapping) -> Thresholds:
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ValueError(f"unknown threshold(s): {', '.join(unknown)}")
        return cls(**{k: float(v) for k, v in d.items()})


def support_measures(t, foot_contact, body_on_ground=None, *, frequency_hz: float,
                     ground_spread_m: float | None = None, slip_m: float | None = None,
                     skip_s: float = 0.0) -> dict:
    """The support-pattern quantities of one run (see the module docstring), as a dict of floats.

    ``t`` (N,) sample times [s]; ``foot_contact`` (N, 4) bool FR, FL, BL, BR;
    ``body_on_ground`` (N,) bool or None (then 0); ``frequency_hz`` the gait's
    f (cycles for the per-cycle figures); ``slip_m`` the run's total heel slip
    (all limbs) and ``ground_spread_m`` s = 2 rho sin(pi D) for the slip
    figures (NaN without them). Samples before ``skip_s`` are left out; the
    fractions weight each sample by its interval, so irregular samples are
    fine. All NaN when fewer than two samples remain.
    """
    t = np.asarray(t, dtype=float).ravel()
    c = np.asarray(foot_contact, dtype=bool).reshape(len(t), 4)
    b = np.zeros(len(t), dtype=bool) if body_on_ground is None else np.asarray(body_on_ground, dtype=bool).ravel()
    if len(b) != len(t):
        raise ValueError(f"body_on_ground has {len(b)} samples, t has {len(t)}")
    nan = {k: float("nan") for k in SUPPORT_KEYS}
    if not (math.isfinite(frequency_hz) and frequency_hz > 0):
        raise ValueError(f"frequency_hz must be positive, got {frequency_hz}")
    keep = t >= t[0] + skip_s if len(t) else np.zeros(0, dtype=bool)
    t, c, b = t[keep], c[keep], b[keep]
    if len(t) < 2 or not t[-1] > t[0]:
        return nan
    # each sample stands for the interval up to the next one (the last one for none)
    w = np.append(np.diff(t), 0.0)
    T = float(w.sum())
    n = c.sum(axis=1)
    diag = ((c == _DIAG_A).all(axis=1)) | ((c == _DIAG_B).all(axis=1))

    def frac(mask) -> float:
        return float(np.sum(w[mask]) / T)

    out = {
        "flight_fraction": frac(n == 0),
        "single_foot_fraction": frac(n == 1),
        "diagonal_fraction": frac(diag),
        "other_pair_fraction": frac((n == 2) & ~diag),
        "three_feet_fraction": frac(n == 3),
        "four_feet_fraction": frac(n == 4),
        "body_ground_fraction": frac(b),
        "drag_fraction": frac(b | (n >= 3)),
    }
    pair = np.where((c == _DIAG_A).all(axis=1), 1, np.where((c == _DIAG_B).all(axis=1), 2, 0))
    seq = pair[pair > 0]
    switches = int(np.sum(seq[1:] != seq[:-1])) if len(seq) > 1 else 0
    cycles = T * frequency_hz
    out["diagonal_alternations_per_cycle"] = switches / cycles
    if slip_m is not None and math.isfinite(slip_m):
        per = float(slip_m) / 4.0 / cycles
        out["heel_slip_per_cycle_m"] = per
        out["slip_ratio"] = per / ground_spread_m if ground_spread_m and ground_spread_m > 0 else float("nan")
    else:
        out["heel_slip_per_cycle_m"] = out["slip_ratio"] = float("nan")
    return out


@dataclass(frozen=True)
class Classification:
    label: str
    reasons: tuple = field(default_factory=tuple)

    def __str__(self) -> str:
        return f"{self.label} ({'; '.join(self.reasons)})" if self.reasons else self.label


def _num(q: Mapping, key: str) -> float:
    v = q.get(key)
    try:
        v = float(v)
    except (TypeError, ValueError):
        return float("nan")
    return v


def classify(q: Mapping, thresholds: Thresholds | None = None) -> Classification:
    """The label of one run from its measured quantities (module docstring).

    ``q``: a mapping with ``outcome`` and the fields of :data:`SUPPORT_KEYS`,
    ``net_speed_mps``, ``roll_max_rad``, ``pitch_max_rad`` (a sweep row or
    ``TrialResult.to_dict()`` has them). A missing quantity never makes a
    label hold: without its measures a trial cannot be a trot.
    """
    th = thresholds or Thresholds()
    outcome = str(q.get("outcome", ""))
    if outcome not in ("ok", "fell"):
        return Classification("not_run", (f"outcome {outcome or '?'}",))
    if outcome == "fell" or bool(q.get("fell")):
        return Classification("fell", ("the simulator's fall criterion (tilt or body height)",))
    v = _num(q, "net_speed_mps")
    if not v >= th.min_net_speed_mps:
        return Classification("stalled", (f"net speed {v * 100:.2f} cm/s < {th.min_net_speed_mps * 100:g} cm/s",))
    slip = _num(q, "slip_ratio")
    if slip > th.max_slip_ratio:
        return Classification("slipping", (f"heel slip {slip:.2f} ground spreads per cycle > {th.max_slip_ratio:g}",))
    drag = _num(q, "drag_fraction")
    if drag > th.max_drag_fraction:
        return Classification("crawl", (f"body down or >= 3 feet down {drag:.0%} of the time "
                                        f"> {th.max_drag_fraction:.0%}",))
    diag, alt = _num(q, "diagonal_fraction"), _num(q, "diagonal_alternations_per_cycle")
    flight = _num(q, "flight_fraction")
    tilt = max(_num(q, "roll_max_rad"), _num(q, "pitch_max_rad"))
    why = []
    if not diag >= th.min_diagonal_fraction:
        why.append(f"diagonal-pair support {diag:.0%} < {th.min_diagonal_fraction:.0%}")
    if not alt >= th.min_alternations_per_cycle:
        why.append(f"{alt:.2f} diagonal alternations per cycle < {th.min_alternations_per_cycle:g}")
    if not flight <= th.max_flight_fraction:
        why.append(f"flight {flight:.0%} > {th.max_flight_fraction:.0%}")
    if not tilt <= th.max_tilt_rad:
        why.append(f"tilt {math.degrees(tilt):.0f} deg > {math.degrees(th.max_tilt_rad):.0f} deg")
    if why:
        return Classification("irregular", tuple(why))
    return Classification("trot", (f"diagonal pairs alternate ({diag:.0%} of the time, {alt:.2f} per cycle), "
                                   f"net speed {v * 100:.2f} cm/s",))
