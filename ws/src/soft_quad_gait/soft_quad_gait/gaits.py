"""Trot, turn, crawl and stand gaits of the soft quadruped, eqs. (13)-(25).

Everything is ROS-free numpy. A :class:`Gait` is built from
:class:`GaitParams`, validated once up front (ranges, NaN, reachability of
every heel target over the whole cycle) and then sampled at any time.

Interpretations of the paper (each one is tested in tests/gait/):

1. Stance angle (Sec. III-A). Eqs. (13)-(16) need the stance angle varphi
   but the paper never relates it to D. The heel moves "at uniform angular
   speed" and eq. (16) makes the swing angle run from 0 at t = t_s to
   2 pi (1 - D) at t = tau. The swing arc of Fig. 4 runs from -varphi to
   +varphi the long way round, i.e. through 2 pi - 2 varphi, so
   2 pi - 2 varphi = 2 pi (1 - D), i.e. **varphi = pi D** (the chord spans
   2 varphi = 2 pi D: the same angular speed 2 pi / tau on chord and arc).
   With D = 0.2, varphi = 36 deg and the ground spread (17) is
   s = 2 rho sin(pi D).

2. The frame of the trajectory. (x_j, y_j) are in the limb frame {O_j}: x_j
   is the distance along +X_j, which points DOWN for every limb (eq. 10), so
   x_d is a downward distance and the stance chord x = x_d + rho cos(varphi)
   is the lowest part of the path (the ground distance x_g of Sec. V-C).
   y_j runs along +Y_j, which points forward (+x of {O_R}) for FR and BR but
   BACKWARD for FL and BL (eq. 10b). Eq. (14) moves the heel from
   +rho sin(varphi) to -rho sin(varphi) during stance. Taken literally in
   every limb's own frame ("identical limb trajectories at each limb",
   Sec. III-A) that moves the left heels forward on the ground, pushing the
   robot backward. We therefore **mirror y_j (theta -> -theta) on the left
   limbs**, so every limb's heel moves in -x of {O_R} during stance for a
   forward gait. Walking backward (direction = -1) mirrors y_j on all limbs.

3. Trot timing, eqs. (18)-(20). The paper adds omega_d = pi to the
   trajectory ANGLE of FR and BL in (18)-(19) and also introduces a time
   shift Delta t with "t_s = t_s + Delta t". Added to the angle, pi puts the
   stance chord on TOP of the circle (x = x_d - rho cos varphi), so the
   "stance" would happen in the air; we do not do that. Our reading:
   * omega_d = pi is a phase (time) shift of half a cycle: FL and BR
     (omega = 0) start their stance at t = 0, FR and BL at t = tau / 2;
   * "t_s = t_s + Delta t" lengthens every limb's stance to
     t_s' = t_s + Delta t = k tau, which is exactly eq. (20) rearranged:
     Delta t = tau (k - D)  <=>  k = D + Delta t / tau (k > D  <=>  Delta t > 0).
     The chord keeps its geometry (varphi = pi D from item 1) and is
     traversed uniformly in [0, k tau); the arc uniformly in [k tau, tau).
   With this reading the paper's requirement "at least one diagonal limb
   pair is always at the stance phase during the stance-swing transition"
   holds exactly when k >= 1/2: then each pair lifts off while the other
   pair is already down (and all four limbs briefly touch, Sec. IV). The
   paper's best trot (f = 0.8 Hz, D = 0.2, Delta t = 0.42 s) has
   k = 0.536. For k < 1/2 (e.g. Delta t = 0.42 s at f = 0.25 Hz) the gait is
   still generated but has flight phases; :meth:`Gait.support_overlap`
   reports it. With Delta t = 0 the fundamental trajectory (13)-(16) is
   recovered exactly.

4. Turning, eqs. (21)-(25). turn_radius_m = lambda > 0 turns LEFT (centre of
   the turn on +y, REP-103): the right limbs FR, BR are the outer ones with
   stride rho_O, the left limbs the inner ones with rho_I = stride_radius_m.
   rho_O = (|lambda| + d_O) / (|lambda| - d_I) rho_I  (24).
   d_O, d_I are "the horizontal distance to the ground spread from the limb
   origin", which the paper takes from z_j (eq. 5c) during stance; we use the
   heel's z_j at the middle of the chord (heel at (x_d + rho cos varphi, 0)),
   solving (24) for rho_O as a fixed point because d_O depends on rho_O. For
   the paper's worked example (lambda = 40 cm, x_d = 10 cm, D = 0.2,
   rho_I = 4 cm) that gives d_I = 18.1 cm and rho_O > 10 cm, out of reach; the
   paper's rho_O = 6 cm is reproduced only with d_O = d_I = 8 cm, which no
   quantity of the model gives. GaitParams.heel_offset_m > 0 therefore
   overrides d_O = d_I (0.08 reproduces the paper's example).
   Body bending: phi_B = L / |lambda| (25), with L = 0.24 m: at lambda =
   40 cm that is 0.6 rad = 34.4 deg, NOT the 37.2 deg the paper prints (that
   would need L = 0.26 m or lambda = 0.370 m); we follow eq. (25).
   theta_B: the body module's +Y_B points to -y (eq. 10c), so theta_B = +pi/2
   bends its far end to the right; for a left turn the body must curve
   towards the turn centre (+y): **theta_B = -pi/2 for lambda > 0 and
   +pi/2 for lambda < 0**.

5. Crawl (Sec. V-F; the gait of the earlier work [39], not specified in this
   paper). Eqs. (18)-(19) give the diagonal pair FR+BL the phase omega_d and
   FL+BR the phase 0, the two limbs of a pair in phase; the crawls of
   Sec. V-F shift "between diagonal limb pairs" by omega_d in [0, pi]. Our
   reading: omega_d is a time shift of omega_d / (2 pi) of a cycle (as for
   the trot, item 3) between the pairs: **FR and BL start their stance at
   t = 0, FL and BR at t = omega_d tau / (2 pi)**. Each limb is on the
   ground for 3/4 of the cycle (chord traversed uniformly in [0, 3 tau/4),
   arc in [3 tau/4, tau): a crawl's duty factor, larger than a trot's, as
   Sec. V-G says); D only fixes the chord angle varphi = pi D. omega_d = pi
   is then the trot's pair timing with a crawl's stance (a diagonal pair is
   always down); from omega_d = pi/2 down to 0 the pairs' swings overlap:
   all four limbs are in the air for (1/4 - omega_d / 2 pi) of the cycle, and
   at omega_d = 0 all four limbs move together.
   While all four swing, nothing holds the body up: it drops until something
   touches the floor. The swing arc of eqs. (13)-(14) rises to x_d - rho
   below the limb origin (4 cm for the trot's x_d = 10 cm, rho = 6 cm, i.e.
   below the body's underside), so the dropping body lands on the swinging
   heels, which move forward and drag it back: measured on the PyBullet
   model, the body falls from 14.7 to 5.4 cm in each swing and moves back at
   up to 60 cm/s, and omega_d = 0 walks backwards (-1 to -7 cm/s). Such a
   crawl can only advance when the body rests on its belly while the limbs
   swing, i.e. when the swing arc rises above the limb origin, x_d < rho;
   that is the paper's own description of crawling: low x_d "prompts a
   transition from trotting to crawling, as the limb tip extends farther
   from the robot body, aligning the trajectory origin (x_0, y_0)
   horizontally with the limb origin" (Sec. IV-C), with "distributed floor
   contacts" (Sec. V-G). The crawl's posture :data:`CRAWL_POSTURE` is
   therefore the lowest x_d and the largest rho of Table IV's grid (x_d =
   7 cm, rho = 10 cm: the arc rises 3 cm above the limb origin);
   :func:`crawl_params` builds a crawl with it. The posture is a default, not
   a rule: a crawl with any valid x_d and rho can be built, and
   :attr:`Gait.swing_clearance_m` (rho - x_d) tells whether its swing clears
   the body. The other reading -- the two limbs of a pair half a cycle apart,
   the pairs omega_d apart -- is not provided: measured, it walks backwards at
   omega_d = 0 and pi with the trot's strides and makes no headway at
   omega_d = pi in the crawl posture either.

6. Differential stride and body bend (the gait map's turn levers, beyond
   eqs. 21-25). ``differential_stride`` = delta in [-2, 2] shrinks the stride
   of one side: delta > 0 turns LEFT with the right limbs at rho and the left
   limbs at rho_L = (1 - delta) rho; delta < 0 turns right with
   rho_R = (1 + delta) rho. rho is then the OUTER stride. Where the inner
   factor is negative (|delta| > 1) the inner limbs step backward with stride
   |1 - |delta|| rho (their stance moves the heel forward): skid steering,
   delta = 2 turns on the spot. This is eq. (24) read for a design radius
   lambda below d (the turn centre between the limbs: rho_I / rho_O =
   (lambda - d) / (lambda + d) < 0). ``body_bend_rad`` = phi_B signed
   (+ = curved for a left turn: theta_B = -pi/2 as in item 4; - = right):
   the body bend as its own lever instead of eq. (25)'s L / lambda. Both 0
   (default) = no effect. They cannot be combined with turn_radius_m (the
   eqs. 21-25 turn), which fixes both itself. Measured response of the model
   to them: README, "Gait map".

7. Stand: every limb holds its stance pose, the heel at (x_g, 0) with
   x_g = x_d + rho cos(varphi), the hanging distance of Sec. V-C (straight
   down from the middle of the chord); the body is straight.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np

from soft_quad_core.constants import (
    BL,
    BR,
    FL,
    FR,
    GAIT_PARAM_RANGES,
    MODULE_LENGTH_M,
    OMEGA_D_RANGE_RAD,
    PHI_MAX_RAD,
)
from soft_quad_core.constants import PAPER_BEST_TROT as _BEST

from .kinematics import MAX_REACH_RATIO, UnreachableError, inverse_kinematics, limb_point

__all__ = [
    "GaitParams",
    "GaitError",
    "GaitSample",
    "Gait",
    "validate_params",
    "PAPER_BEST_TROT",
    "GAITS",
    "RANGES",
    "stance_angle",
    "ground_spread",
    "fundamental_trajectory",
    "outer_stride_radius",
    "body_bend",
    "stance_fraction_trot",
    "min_turn_radius_m",
    "CRAWL_POSTURE",
    "crawl_params",
]

GAITS = ("trot", "crawl", "stand")

#: Allowed ranges (inclusive) of the GaitParams fields. rho, D, x_d, f and
#: Delta t are Table IV's test ranges; omega_d is Sec. V-F's [0, pi].
RANGES = {**GAIT_PARAM_RANGES, "omega_d_rad": OMEGA_D_RANGE_RAD,
          "differential_stride": (-2.0, 2.0), "body_bend_rad": (-math.pi, math.pi)}
#: Crawl stance fraction (item 5 of the module docstring).
CRAWL_STANCE_FRACTION = 0.75
#: The crawl's default posture (item 5): Table IV's lowest x_d and largest rho, so that the
#: swing arc rises rho - x_d = 3 cm above the limb origin and clears the body resting on its belly.
CRAWL_POSTURE = {"x_d_m": 0.07, "stride_radius_m": 0.10}


class GaitError(ValueError):
    """An invalid or unreachable gait; the message gives the reason."""


@dataclass(frozen=True)
class GaitParams:
    """Gait parameters (Table III symbols), SI units. Defaults: the paper's best trot (Sec. V-C)."""
    gait: str = "trot"               # "trot" | "crawl" | "stand"
    frequency_hz: float = _BEST["frequency_hz"]          # f = 1/tau
    stride_radius_m: float = _BEST["stride_radius_m"]    # rho (inner-limb rho_I when turning, eq. 24)
    duty_cycle: float = _BEST["duty_cycle"]              # D (fixes the stance angle varphi = pi D)
    x_d_m: float = _BEST["x_d_m"]
    delta_t_s: float = _BEST["delta_t_s"]                # diagonal time shift, eq. (20) (trot only)
    turn_radius_m: float = 0.0       # lambda; 0 = straight, > 0 turn left (REP-103), < 0 turn right
    omega_d_rad: float = math.pi / 2  # crawl phase shift between diagonal pairs, in [0, pi]
    # Additions beyond the shared contract (defaults keep the contract's behaviour):
    direction: int = 1               # +1 walk forward, -1 walk backward (heels move +x in stance)
    heel_offset_m: float = 0.0       # d_O = d_I in eq. (24); 0 = derive from the kinematics (eq. 5c)
    differential_stride: float = 0.0  # delta in [-2, 2]: inner stride (1 - |delta|) rho, > 0 left (item 6)
    body_bend_rad: float = 0.0       # phi_B signed, + = bent for a left turn (item 6); 0 = straight body

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d) -> GaitParams:
        if not isinstance(d, dict):
            raise GaitError(f"gait parameters must be a mapping, got {type(d).__name__}")
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise GaitError(f"unknown gait parameter(s): {', '.join(unknown)}")
        kw = {}
        for f in fields(cls):
            if f.name not in d:
                continue
            v = d[f.name]
            if f.name == "gait":
                if not isinstance(v, str):
                    raise GaitError(f"gait must be a string, got {v!r}")
                kw[f.name] = v
            elif f.name == "direction":
                try:
                    kw[f.name] = int(v)
                except (TypeError, ValueError):
                    raise GaitError(f"direction must be +1 or -1, got {v!r}") from None
            else:
                if isinstance(v, bool):
                    raise GaitError(f"{f.name} must be a number, got {v!r}")
                try:
                    kw[f.name] = float(v)
                except (TypeError, ValueError):
                    raise GaitError(f"{f.name} must be a number, got {v!r}") from None
        return cls(**kw)


PAPER_BEST_TROT = GaitParams()   # rho = 6 cm, D = 0.2, x_d = 10 cm, f = 0.8 Hz, Delta t = 0.42 s


def crawl_params(omega_d_rad: float = math.pi / 2, frequency_hz: float = 0.75, **overrides) -> GaitParams:
    """A crawl (module docstring, item 5) in its default posture :data:`CRAWL_POSTURE`.

    The other fields are the best trot's (D = 0.2); ``overrides`` replace any
    field, including the posture.
    """
    return GaitParams(**{**PAPER_BEST_TROT.to_dict(), **CRAWL_POSTURE, "gait": "crawl",
                         "omega_d_rad": float(omega_d_rad), "frequency_hz": float(frequency_hz), **overrides})


@dataclass(frozen=True)
class GaitSample:
    """One sample: curve parameters in module order FR, FL, BL, BR, B."""
    theta: np.ndarray    # (5,) [rad]
    phi: np.ndarray      # (5,) [rad]
    stance: np.ndarray   # (4,) bool, FR, FL, BL, BR
    phase: float         # t / tau mod 1


# --------------------------------------------------------------------------
# The equations
# --------------------------------------------------------------------------

def stance_angle(duty_cycle):
    """Stance angle varphi = pi D (uniform angular speed, eqs. 15-16; see docstring item 1)."""
    return np.pi * np.asarray(duty_cycle, dtype=float)


def ground_spread(stride_radius_m, duty_cycle):
    """Ground spread s = 2 rho sin(varphi), eq. (17)."""
    return 2.0 * np.asarray(stride_radius_m, dtype=float) * np.sin(stance_angle(duty_cycle))


def stance_fraction_trot(duty_cycle, delta_t_s, frequency_hz):
    """k = D + Delta t / tau = D + Delta t f, eq. (20) rearranged (docstring item 3)."""
    return duty_cycle + delta_t_s * frequency_hz


def fundamental_trajectory(u, stride_radius_m, x_d_m, duty_cycle, stance_fraction=None):
    """Heel position (x_j, y_j) in {O_j} at cycle phase u = t/tau in [0, 1), eqs. (13)-(16).

    ``stance_fraction`` (default D) is the fraction of the cycle spent on the
    chord. With the default this is exactly (13)-(16):
      stance 0 <= t < t_s:  x = x_0 + rho cos(varphi),  y = y_0 + (1 - 2t/t_s) rho sin(varphi)
      swing t_s <= t < tau: x = x_0 + rho cos(varphi + vartheta), y = y_0 - rho sin(varphi + vartheta)
      vartheta = 2 pi (t/tau - D)  (16),   varphi = pi D,   (x_0, y_0) = (x_d, 0).
    With a stance fraction beta != D (trot with Delta t, crawl) the chord is
    traversed uniformly in [0, beta) and the arc (2 pi - 2 varphi) uniformly
    in [beta, 1). Returns (x, y, in_stance), broadcasting over u and the
    other arguments.
    """
    u = np.mod(np.asarray(u, dtype=float), 1.0)
    rho = np.asarray(stride_radius_m, dtype=float)
    vphi = stance_angle(duty_cycle)
    beta = np.asarray(duty_cycle if stance_fraction is None else stance_fraction, dtype=float)
    stance = u < beta
    x0, y0 = np.asarray(x_d_m, dtype=float), 0.0
    swing_angle = (2.0 * np.pi - 2.0 * vphi) * (u - beta) / (1.0 - beta)        # eq. (16) when beta = D
    x = np.where(stance, x0 + rho * np.cos(vphi), x0 + rho * np.cos(vphi + swing_angle))          # (13)
    y = np.where(stance, y0 + (1.0 - 2.0 * u / beta) * rho * np.sin(vphi),
                 y0 - rho * np.sin(vphi + swing_angle))                                          # (14)
    return x, y, stance


def outer_stride_radius(turn_radius_m, rho_inner_m, d_outer_m, d_inner_m):
    """rho_O = (lambda + d_O) / (lambda - d_I) rho_I, eq. (24) (lambda = |turn radius| > d_I)."""
    lam = abs(float(turn_radius_m))
    if not lam > d_inner_m:
        raise GaitError(f"turn radius {lam:.3f} m must exceed the inner heel distance d_I = {d_inner_m:.3f} m (eq. 21)")
    return (lam + d_outer_m) / (lam - d_inner_m) * rho_inner_m


def body_bend(turn_radius_m, L=MODULE_LENGTH_M):
    """(theta_B, phi_B) of the body module while turning, eq. (25): phi_B = L/|lambda|.

    theta_B = -pi/2 for lambda > 0 (left turn), +pi/2 for lambda < 0 (right
    turn), (0, 0) for lambda = 0 (straight): docstring item 4.
    """
    lam = float(turn_radius_m)
    if lam == 0.0:
        return 0.0, 0.0
    return (-math.pi / 2 if lam > 0 else math.pi / 2), L / abs(lam)


def min_turn_radius_m(params: GaitParams) -> float:
    """Tightest feasible |lambda| [m] for these parameters (their turn_radius_m is ignored).

    At the limit the outer stride is the largest reachable one, rho_O = rho_max, and
    eq. (24) solved for lambda gives lambda_min = (d_O rho_I + d_I rho_max) / (rho_max - rho_I);
    it must also exceed d_I (eq. 21) and L/pi (phi_B <= pi, eq. 25). inf if rho_I itself is
    at the reach limit. Raises GaitError for invalid parameters.
    """
    base = GaitParams(**{**params.to_dict(), "turn_radius_m": 0.0, "gait": "trot"})
    _check_fields(base)
    L = MODULE_LENGTH_M
    rho_i = float(params.stride_radius_m)
    rmax = _max_reachable_rho(params.x_d_m, params.duty_cycle, L)
    if rho_i >= rmax:
        return math.inf
    try:
        if params.heel_offset_m > 0.0:
            d_i = d_o = float(params.heel_offset_m)
        else:
            d_i = _heel_lateral_distance(rho_i, params.x_d_m, params.duty_cycle, L)
            d_o = _heel_lateral_distance(rmax, params.x_d_m, params.duty_cycle, L)
    except UnreachableError as e:
        raise GaitError(f"turn unreachable: {e}") from None
    lam = (d_o * rho_i + d_i * rmax) / (rmax - rho_i)
    return max(lam, d_i, L / PHI_MAX_RAD)


def _heel_lateral_distance(rho, x_d, duty_cycle, L=MODULE_LENGTH_M):
    """d = z_j of the heel at the middle of the chord (eq. 5c after eq. 6)."""
    xg = x_d + rho * math.cos(math.pi * duty_cycle)
    theta, phi = inverse_kinematics(xg, 0.0, L)
    return float(limb_point(theta, phi, 1.0, L)[2])


def _max_reachable_rho(x_d, duty_cycle, L=MODULE_LENGTH_M):
    """Largest rho whose whole trajectory is reachable: the chord ends are the farthest points.

    |p|^2 = x_d^2 + rho^2 + 2 x_d rho cos(varphi) = (MAX_REACH_RATIO L)^2.
    """
    c = math.cos(math.pi * duty_cycle)
    R = MAX_REACH_RATIO * L
    disc = (x_d * c) ** 2 - (x_d * x_d - R * R)
    return -x_d * c + math.sqrt(max(disc, 0.0))


# --------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------

def validate_params(params) -> None:
    """Raise GaitError if ``params`` is not a valid, reachable gait (the message says why)."""
    Gait(params)


def _check_fields(p: GaitParams):
    if not isinstance(p, GaitParams):
        raise GaitError(f"expected GaitParams, got {type(p).__name__}")
    if p.gait not in GAITS:
        raise GaitError(f"unknown gait {p.gait!r}; expected one of {', '.join(GAITS)}")
    for name in ("frequency_hz", "stride_radius_m", "duty_cycle", "x_d_m", "delta_t_s",
                 "turn_radius_m", "omega_d_rad", "heel_offset_m", "differential_stride", "body_bend_rad"):
        v = getattr(p, name)
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
            raise GaitError(f"{name} must be a number, got {v!r}")
        if not math.isfinite(v):
            raise GaitError(f"{name} must be finite, got {v}")
    for name, (lo, hi) in RANGES.items():
        v = float(getattr(p, name))
        if not (lo - 1e-12 <= v <= hi + 1e-12):
            raise GaitError(f"{name} = {v:g} is out of range [{lo:g}, {hi:g}]")
    if p.direction not in (1, -1):
        raise GaitError(f"direction must be +1 (forward) or -1 (backward), got {p.direction!r}")
    if p.heel_offset_m < 0.0:
        raise GaitError(f"heel_offset_m must be >= 0 (0 = from the kinematics), got {p.heel_offset_m}")
    if p.turn_radius_m != 0.0 and (p.differential_stride != 0.0 or p.body_bend_rad != 0.0):
        raise GaitError("turn_radius_m (the eqs. 21-25 turn) cannot be combined with differential_stride or "
                        "body_bend_rad (which set the strides and the body bend themselves); use one or the other")


# --------------------------------------------------------------------------
# The gait
# --------------------------------------------------------------------------

class Gait:
    """A validated gait that can be sampled at any time t [s] (t = 0: start of FL/BR stance)."""

    def __init__(self, params: GaitParams):
        _check_fields(params)
        self.params = params
        p = params
        self.period_s = 1.0 / float(p.frequency_hz)
        L = MODULE_LENGTH_M
        self.stance_angle_rad = math.pi * p.duty_cycle
        # Per-limb stride radius (eq. 24), phase delay (cycle fraction), stance fraction, y sign.
        rho = np.full(4, float(p.stride_radius_m))
        self.theta_B, self.phi_B = 0.0, 0.0
        self.d_outer_m = self.d_inner_m = None
        if p.gait != "stand" and p.turn_radius_m != 0.0:
            try:
                rho = self._turn_strides(p)
            except UnreachableError as e:
                raise GaitError(f"turn unreachable: {e}") from None
            self.theta_B, self.phi_B = body_bend(p.turn_radius_m, L)
            if self.phi_B > PHI_MAX_RAD:
                raise GaitError(f"turn radius {abs(p.turn_radius_m):.3f} m too tight: body bend "
                                f"phi_B = L/lambda = {self.phi_B:.2f} rad exceeds pi (eq. 25)")
        ysign = np.array([1.0, -1.0, -1.0, 1.0]) * p.direction    # mirror the left limbs (item 2)
        if p.gait != "stand" and (p.differential_stride != 0.0 or p.body_bend_rad != 0.0):
            rho, inner_sign = self._differential_strides(p)
            ysign = ysign * inner_sign
            if p.body_bend_rad != 0.0:
                self.theta_B = -math.pi / 2 if p.body_bend_rad > 0 else math.pi / 2
                self.phi_B = abs(float(p.body_bend_rad))
        self.stride_radii_m = rho
        if p.gait == "trot":
            k = stance_fraction_trot(p.duty_cycle, p.delta_t_s, p.frequency_hz)
            if not k < 1.0:
                raise GaitError(
                    f"delta_t_s = {p.delta_t_s:g} s too long at f = {p.frequency_hz:g} Hz: stance "
                    f"t_s + delta_t = {k * self.period_s:.3f} s leaves no swing in a {self.period_s:.3f} s "
                    f"cycle (need D + delta_t f < 1, eq. 20)")
            self.stance_fraction = float(k)
            delay = np.array([0.5, 0.0, 0.5, 0.0])          # omega_FR = omega_BL = pi, omega_FL = omega_BR = 0
        elif p.gait == "crawl":
            self.stance_fraction = CRAWL_STANCE_FRACTION
            w = p.omega_d_rad / (2.0 * math.pi)
            delay = np.array([0.0, w, 0.0, w])                     # FR, FL, BL, BR: pairs in phase
        else:
            self.stance_fraction = 1.0
            delay = np.zeros(4)
        self.phase_delay = delay
        self.y_sign = ysign
        # Stance pose (item 6)
        xg = p.x_d_m + rho * math.cos(self.stance_angle_rad)
        th, ph = self._ik(xg, np.zeros(4), "stance pose")
        self._stance_theta = np.append(th * 0.0, self.theta_B if p.gait != "stand" else 0.0)
        self._stance_phi = np.append(ph, self.phi_B if p.gait != "stand" else 0.0)
        # Reachability over the whole cycle: the analytic farthest points (chord ends) below,
        # plus the paper's 100-point discretisation through the IK itself.
        self._max_rate = None
        if p.gait != "stand":
            u = np.linspace(0.0, 1.0, 100, endpoint=False)
            self._ik(*self._heel_xy(u[:, None] * self.period_s), "trajectory")
            rmax = _max_reachable_rho(p.x_d_m, p.duty_cycle, L)
            if np.any(rho > rmax + 1e-12):
                j = int(np.argmax(rho))
                raise GaitError(f"stride radius {rho[j]:.4f} m of limb {('FR', 'FL', 'BL', 'BR')[j]} is "
                                f"unreachable at x_d = {p.x_d_m:g} m, D = {p.duty_cycle:g}: the chord ends "
                                f"exceed the limb's reach {MAX_REACH_RATIO * L:.4f} m (max rho {rmax:.4f} m)")

    # -- construction helpers ------------------------------------------------
    def _turn_strides(self, p):
        lam = abs(float(p.turn_radius_m))
        L = MODULE_LENGTH_M
        rho_i = float(p.stride_radius_m)
        rmax = _max_reachable_rho(p.x_d_m, p.duty_cycle, L)
        if rho_i > rmax:
            raise GaitError(f"inner stride radius {rho_i:.4f} m is unreachable at x_d = {p.x_d_m:g} m, "
                            f"D = {p.duty_cycle:g}: the chord ends exceed the limb's reach "
                            f"{MAX_REACH_RATIO * L:.4f} m (max rho {rmax:.4f} m)")
        if p.heel_offset_m > 0.0:
            d_i = d_o_fixed = float(p.heel_offset_m)
        else:
            d_i = _heel_lateral_distance(rho_i, p.x_d_m, p.duty_cycle, L)
            d_o_fixed = None
        if not lam > d_i:
            raise GaitError(f"turn radius {lam:.3f} m is tighter than the inner heel distance "
                            f"d_I = {d_i:.3f} m (eq. 21 needs lambda > d_I)")

        def d_o(r):
            return d_o_fixed if d_o_fixed is not None else _heel_lateral_distance(r, p.x_d_m, p.duty_cycle, L)

        # rho_O = ratio(rho_O) rho_I; h is increasing in rho (d_O falls as rho grows), so bisect.
        def h(r):
            return r - outer_stride_radius(lam, rho_i, d_o(r), d_i)

        if h(rmax) < 0.0:
            need = outer_stride_radius(lam, rho_i, d_o(rmax), d_i)
            lam_min = (d_o(rmax) * rho_i + d_i * rmax) / (rmax - rho_i) if rmax > rho_i else math.inf
            raise GaitError(f"turn radius {lam:.3f} m too tight for rho_I = {rho_i:.3f} m: eq. (24) needs "
                            f"an outer stride rho_O >= {need:.4f} m but at most {rmax:.4f} m is reachable "
                            f"at x_d = {p.x_d_m:g} m, D = {p.duty_cycle:g} (tightest feasible turn radius "
                            f"{lam_min:.3f} m)")
        lo, hi = rho_i, rmax
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if h(mid) < 0.0:
                lo = mid
            else:
                hi = mid
        rho_o = 0.5 * (lo + hi)
        self.d_inner_m, self.d_outer_m = d_i, d_o(rho_o)
        self.rho_outer_m, self.rho_inner_m = rho_o, rho_i
        rho = np.empty(4)
        if p.turn_radius_m > 0:      # left turn: right limbs outer
            rho[[FR, BR]] = rho_o
            rho[[FL, BL]] = rho_i
        else:
            rho[[FL, BL]] = rho_o
            rho[[FR, BR]] = rho_i
        return rho

    @staticmethod
    def _differential_strides(p):
        """Per-limb stride radii (>= 0) and stance-direction signs of item 6 (differential_stride)."""
        delta = float(p.differential_stride)
        rho = np.full(4, float(p.stride_radius_m))
        sign = np.ones(4)
        if delta != 0.0:
            inner = [FL, BL] if delta > 0 else [FR, BR]
            factor = 1.0 - abs(delta)
            rho[inner] = abs(factor) * p.stride_radius_m
            if factor < 0.0:
                sign[inner] = -1.0
        return rho, sign

    def _ik(self, x, y, what):
        try:
            return inverse_kinematics(x, y, MODULE_LENGTH_M)
        except UnreachableError as e:
            raise GaitError(f"{self.params.gait} {what} unreachable: {e}") from None

    def _heel_xy(self, t):
        """Heel targets (x_j, y_j) in each limb's frame for times t (..., 1) -> (..., 4)."""
        u = np.mod(np.asarray(t, dtype=float) / self.period_s - self.phase_delay, 1.0)
        x, y, _ = fundamental_trajectory(u, self.stride_radii_m, self.params.x_d_m,
                                         self.params.duty_cycle, self.stance_fraction)
        return x, y * self.y_sign

    # -- public API ----------------------------------------------------------
    def limb_phase(self, t):
        """Each limb's own cycle phase u_j in [0, 1) (0 = start of its stance), (..., 4)."""
        return np.mod(np.asarray(t, dtype=float)[..., None] / self.period_s - self.phase_delay, 1.0)

    def heel_targets(self, t):
        """Heel targets (x_j, y_j) in {O_j} at times t, shape (N, 4) each (stand: the stance pose)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if self.params.gait == "stand":
            xg = self.params.x_d_m + self.stride_radii_m * math.cos(self.stance_angle_rad)
            return np.broadcast_to(xg, t.shape + (4,)).copy(), np.zeros(t.shape + (4,))
        return self._heel_xy(t[:, None])

    def sample_array(self, t):
        """Vectorised samples at times t (N,): theta (N,5), phi (N,5), stance (N,4) bool, phase (N,)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if t.ndim != 1:
            t = t.ravel()
        if not np.all(np.isfinite(t)):
            raise GaitError("sample time must be finite")
        n = t.shape[0]
        phase = np.mod(t / self.period_s, 1.0)
        theta = np.empty((n, 5))
        phi = np.empty((n, 5))
        if self.params.gait == "stand":
            theta[:] = self._stance_theta
            phi[:] = self._stance_phi
            return theta, phi, np.ones((n, 4), dtype=bool), phase
        u = np.mod(t[:, None] / self.period_s - self.phase_delay, 1.0)
        x, y, stance = fundamental_trajectory(u, self.stride_radii_m, self.params.x_d_m,
                                              self.params.duty_cycle, self.stance_fraction)
        th, ph = inverse_kinematics(x, y * self.y_sign, MODULE_LENGTH_M)
        theta[:, :4] = th
        phi[:, :4] = ph
        theta[:, 4] = self.theta_B
        phi[:, 4] = self.phi_B
        return theta, phi, stance, phase

    def sample(self, t: float) -> GaitSample:
        theta, phi, stance, phase = self.sample_array(np.array([float(t)]))
        return GaitSample(theta=theta[0], phi=phi[0], stance=stance[0], phase=float(phase[0]))

    def cycle(self, n: int = 100):
        """The paper's discretisation: n points uniformly in [0, tau) (Sec. III-A).

        Returns (t, theta, phi, stance, phase).
        """
        t = np.arange(n) * (self.period_s / n)
        return (t,) + self.sample_array(t)

    def stance_pose(self):
        """(theta (5,), phi (5,)): heels straight below the chord middle at x_g = x_d + rho cos(varphi)
        (the hanging pose of Sec. V-C); body as in the gait (straight for stand)."""
        return self._stance_theta.copy(), self._stance_phi.copy()

    @property
    def swing_clearance_m(self) -> float:
        """How far the top of the swing arc rises above the limb origin, min over limbs: rho - x_d [m].

        Negative: the arc tops out below the limb origin, i.e. below the body's
        underside, so a body that drops while all four limbs swing (a crawl with
        omega_d < pi/2) lands on the swinging heels (module docstring, item 5).
        """
        return float(np.min(self.stride_radii_m) - self.params.x_d_m)

    def all_limbs_swing_fraction(self) -> float:
        """Fraction of a cycle during which all four limbs are in swing at once (0 for a trot with k >= 1/2)."""
        u = np.linspace(0.0, 1.0, 4000, endpoint=False)[:, None]
        stance = np.mod(u - self.phase_delay, 1.0) < self.stance_fraction
        return float(np.mean(~stance.any(axis=1)))

    def support_overlap(self) -> float:
        """Trot: fraction of a cycle during which both diagonal pairs are down at once, 2(k - 1/2).

        Positive: at every stance-swing transition the other pair is on the ground
        (the paper's requirement, Sec. III-B); negative: flight phases of that length.
        """
        return 2.0 * (self.stance_fraction - 0.5)

    def max_bending_rate(self, n: int = 2000) -> float:
        """Largest |d kappa / dt| [rad/s] of any module over a cycle, kappa = phi (cos theta, sin theta)."""
        if self._max_rate is not None and n == 2000:
            return self._max_rate
        t = np.linspace(0.0, self.period_s, n + 1)
        th, ph, _, _ = self.sample_array(t)
        kx, ky = ph * np.cos(th), ph * np.sin(th)
        d = np.hypot(np.diff(kx, axis=0), np.diff(ky, axis=0))
        rate = float(d.max() / (t[1] - t[0]))
        if n == 2000:
            self._max_rate = rate
        return rate
