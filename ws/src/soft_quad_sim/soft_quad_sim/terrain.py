"""Ground of the simulated robot: flat, an inclined plane, boxes (clutter) or a heightfield (rough). ROS-free.

One :class:`Terrain` (``SimConfig.terrain``; YAML mapping ``terrain:`` under
``sim:``, or a spec string ``KIND[:VALUE][,key=value...]``, :func:`parse_spec`)
describes the ground; both engines build the same colliding geometry from it
(PyBullet: an inclined plane, box bodies, a heightfield collision shape;
MuJoCo: a tilted plane geom, box geoms, an hfield), and :meth:`Terrain.height`
is the ground height the start pose is lowered onto and the trial measures
body height above. Every random kind is generated from ``seed`` with its own
``numpy.random.default_rng`` stream, so the same config gives the same ground
bit for bit, on any engine.

Kinds (lengths in m, angles in rad):

* ``flat`` (default): the plane z = 0.
* ``slope``: the plane through the origin rising at ``slope_rad`` towards
  the azimuth ``uphill_rad`` (0 = +x, the robot's initial heading):
  z = tan(slope) (x cos(uphill) + y sin(uphill)). Real inclined geometry:
  gravity stays -z, so the contact normals, the friction cone and the stance
  geometry are those of a robot on an incline. The robot starts with its body
  parallel to the plane, heading +x. Refused beyond 60 deg.
* ``clutter``: ``count`` boxes on the plane z = 0, side lengths uniform in
  [``size_min_m``, ``size_max_m``] (x and y drawn separately), heights uniform
  in [``height_min_m``, ``height_max_m``], yaw uniform, centres uniform in the
  square of side ``area_m`` centred on the origin (the robot starts at the
  origin, so it may start on a box: the start pose is lowered onto it).
* ``rough``: a heightfield on a square of side ``extent_m`` centred on the
  origin, grid spacing ``resolution_m``: white Gaussian noise smoothed by a
  Gaussian kernel of standard deviation ``correlation_m`` (periodic
  convolution), shifted to zero mean and scaled so that the grid's standard
  deviation (RMS height) is exactly ``amplitude_m``. Its height correlation
  between two points d apart is exp(-d^2 / (4 correlation_m^2)). Outside the
  square the ground is the plane z = min(height) (the heightfield sits on it).
  Between grid points the height is bilinear in :meth:`Terrain.height`; the
  engines triangulate the grid cells, which differs from bilinear by at most
  a quarter of a cell's height difference across its diagonal.

Friction: ``friction`` is the ground's mu (mu_x = mu_y); 0 takes
``SimConfig.friction`` (the paper's mu = 0.6, Sec. IV-C). The engines use it
times ``SimConfig.friction_boost`` (the paper's +8 %), like the flat floor.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

KINDS = ("flat", "slope", "clutter", "rough")
#: steepest slope accepted [rad]
MAX_SLOPE_RAD = math.radians(60.0)
#: the spec string's bare VALUE sets this field per kind
SPEC_VALUE_FIELD = {"slope": "slope_rad", "clutter": "height_max_m", "rough": "amplitude_m"}
#: largest heightfield grid accepted (points per side)
MAX_GRID_POINTS = 1024


@dataclass(frozen=True)
class Box:
    """One clutter box: centre of its base (x, y) [m], yaw [rad], size (sx, sy, h) [m]; it stands on z = 0."""
    x: float
    y: float
    yaw_rad: float
    sx: float
    sy: float
    h: float


@dataclass(frozen=True)
class Terrain:
    kind: str = "flat"
    seed: int = 0
    friction: float = 0.0              # ground mu; 0 -> SimConfig.friction (the paper's 0.6)
    # slope
    slope_rad: float = 0.0
    uphill_rad: float = 0.0            # azimuth of the uphill direction (0 = +x)
    # clutter
    count: int = 60
    height_min_m: float = 0.005
    height_max_m: float = 0.02
    size_min_m: float = 0.03
    size_max_m: float = 0.10
    area_m: float = 2.0
    # rough
    amplitude_m: float = 0.01          # RMS height of the grid
    correlation_m: float = 0.10        # Gaussian smoothing length
    resolution_m: float = 0.02         # grid spacing
    extent_m: float = 4.0              # side of the square heightfield

    # -- validation and (de)serialisation -----------------------------------------
    def validate(self) -> None:
        """Raise ValueError (with the offending field) on a bad parameter."""
        if self.kind not in KINDS:
            raise ValueError(f"terrain kind must be one of {KINDS}, got {self.kind!r}")
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, float) and not math.isfinite(v):
                raise ValueError(f"terrain {f.name} = {v!r} is not finite")
        if not (isinstance(self.seed, int) and 0 <= self.seed < 2 ** 32):
            raise ValueError(f"terrain seed must be an int in [0, 2^32), got {self.seed!r}")
        if not 0.0 <= self.friction <= 10.0:
            raise ValueError(f"terrain friction must be in [0, 10] (0 = SimConfig.friction), got {self.friction!r}")
        if not 0.0 <= self.slope_rad <= MAX_SLOPE_RAD:
            raise ValueError(f"terrain slope_rad must be in [0, {MAX_SLOPE_RAD:.4f}] rad (0-60 deg), got "
                             f"{self.slope_rad!r} rad ({math.degrees(self.slope_rad):.1f} deg)")
        if not -2 * math.pi <= self.uphill_rad <= 2 * math.pi:
            raise ValueError(f"terrain uphill_rad must be in [-2 pi, 2 pi], got {self.uphill_rad!r}")
        if not (isinstance(self.count, int) and 0 <= self.count <= 2000):
            raise ValueError(f"terrain count must be an int in [0, 2000], got {self.count!r}")
        for name in ("height_min_m", "height_max_m"):
            if not 0.0 <= getattr(self, name) <= 0.5:
                raise ValueError(f"terrain {name} must be in [0, 0.5] m, got {getattr(self, name)!r}")
        for name in ("size_min_m", "size_max_m"):
            if not 0.001 <= getattr(self, name) <= 2.0:
                raise ValueError(f"terrain {name} must be in [0.001, 2] m, got {getattr(self, name)!r}")
        if self.height_min_m > self.height_max_m:
            raise ValueError(f"terrain height_min_m ({self.height_min_m}) exceeds height_max_m ({self.height_max_m})")
        if self.size_min_m > self.size_max_m:
            raise ValueError(f"terrain size_min_m ({self.size_min_m}) exceeds size_max_m ({self.size_max_m})")
        if not 0.1 <= self.area_m <= 50.0:
            raise ValueError(f"terrain area_m must be in [0.1, 50] m, got {self.area_m!r}")
        if self.amplitude_m < 0:
            raise ValueError(f"terrain amplitude_m must be >= 0, got {self.amplitude_m!r}")
        if self.amplitude_m > 0.2:
            raise ValueError(f"terrain amplitude_m must be <= 0.2 m, got {self.amplitude_m!r}")
        if not 0.001 <= self.resolution_m <= 0.5:
            raise ValueError(f"terrain resolution_m must be in [0.001, 0.5] m, got {self.resolution_m!r}")
        if not 0.0 < self.correlation_m <= 5.0:
            raise ValueError(f"terrain correlation_m must be in (0, 5] m, got {self.correlation_m!r}")
        if not 0.2 <= self.extent_m <= 50.0:
            raise ValueError(f"terrain extent_m must be in [0.2, 50] m, got {self.extent_m!r}")
        if self.kind == "rough":
            n = self.grid_points
            if n > MAX_GRID_POINTS:
                raise ValueError(f"terrain heightfield of {n} x {n} points is too large (extent_m / resolution_m "
                                 f"must give at most {MAX_GRID_POINTS} points per side)")

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d) -> Terrain:
        """A validated Terrain from a mapping of its fields (unknown keys refused)."""
        if isinstance(d, Terrain):
            d.validate()
            return d
        if not isinstance(d, dict):
            raise ValueError(f"terrain must be a mapping or a spec string, got {type(d).__name__}")
        names = {f.name: f for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - set(names))
        if unknown:
            raise ValueError(f"unknown terrain keys: {unknown} (known: {sorted(names)})")
        kw = {}
        for k, v in d.items():
            default = names[k].default
            try:
                if isinstance(default, int):
                    if isinstance(v, bool) or (isinstance(v, float) and not v.is_integer()):
                        raise ValueError
                    kw[k] = int(v)
                elif isinstance(default, float):
                    if isinstance(v, bool):
                        raise ValueError
                    kw[k] = float(v)
                else:
                    kw[k] = str(v)
            except (TypeError, ValueError):
                raise ValueError(f"terrain {k}: cannot use {v!r}") from None
        t = cls(**kw)
        t.validate()
        return t

    def spec(self) -> str:
        """The shortest spec string (:func:`parse_spec`) that gives this terrain."""
        default = Terrain(kind=self.kind)
        parts = [self.kind]
        main = SPEC_VALUE_FIELD.get(self.kind)
        if main is not None:
            parts[0] += f":{getattr(self, main):.6g}"
        extra = [f"{f.name}={getattr(self, f.name):.6g}" if isinstance(getattr(self, f.name), float)
                 else f"{f.name}={getattr(self, f.name)}"
                 for f in dataclasses.fields(self) if f.name not in ("kind", main)
                 and getattr(self, f.name) != getattr(default, f.name)]
        return ",".join(parts + extra)

    # -- geometry ------------------------------------------------------------------------
    @property
    def grid_points(self) -> int:
        """Points per side of the heightfield grid (odd, so that the origin is a grid point)."""
        n = int(round(self.extent_m / self.resolution_m)) + 1
        return n + 1 if n % 2 == 0 else n

    def mu(self, default_mu: float) -> float:
        """The ground's mu: ``friction``, or ``default_mu`` (SimConfig.friction) when it is 0."""
        return self.friction if self.friction > 0 else float(default_mu)

    @property
    def normal(self) -> np.ndarray:
        """Unit normal of the ground plane (slope; +z for every other kind)."""
        if self.kind != "slope":
            return np.array([0.0, 0.0, 1.0])
        a, u = self.slope_rad, self.uphill_rad
        return np.array([-math.sin(a) * math.cos(u), -math.sin(a) * math.sin(u), math.cos(a)])

    @property
    def uphill_unit(self) -> np.ndarray:
        """Unit vector up the ground plane along ``uphill_rad`` (horizontal +x-like for non-slopes)."""
        a = self.slope_rad if self.kind == "slope" else 0.0
        u = self.uphill_rad
        return np.array([math.cos(a) * math.cos(u), math.cos(a) * math.sin(u), math.sin(a)])

    def tilt_quaternion(self) -> np.ndarray:
        """(x, y, z, w) rotation taking +z to :attr:`normal` (about the horizontal axis across the slope)."""
        if self.kind != "slope" or self.slope_rad == 0.0:
            return np.array([0.0, 0.0, 0.0, 1.0])
        a, u = self.slope_rad, self.uphill_rad
        axis = np.array([math.sin(u), -math.cos(u), 0.0])  # z x n / |z x n|
        s = math.sin(a / 2)
        return np.array([axis[0] * s, axis[1] * s, 0.0, math.cos(a / 2)])

    def tilt_matrix(self) -> np.ndarray:
        x, y, z, w = self.tilt_quaternion()
        return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                         [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                         [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])

    def boxes(self) -> list[Box]:
        """The clutter boxes (empty for other kinds), generated from ``seed``."""
        if self.kind != "clutter" or self.count == 0:
            return []
        rng = np.random.default_rng([self.seed, 1])
        n, half = self.count, self.area_m / 2
        xy = rng.uniform(-half, half, size=(n, 2))
        yaw = rng.uniform(-math.pi, math.pi, size=n)
        size = rng.uniform(self.size_min_m, self.size_max_m, size=(n, 2))
        h = rng.uniform(self.height_min_m, self.height_max_m, size=n)
        return [Box(float(xy[i, 0]), float(xy[i, 1]), float(yaw[i]), float(size[i, 0]), float(size[i, 1]),
                    float(h[i])) for i in range(n) if h[i] > 0]

    def heightfield(self) -> np.ndarray:
        """(n, n) heights [m] of the rough grid, row i at y_i, column j at x_j (:meth:`grid_axis`)."""
        if self.kind != "rough":
            raise ValueError(f"terrain {self.kind!r} has no heightfield")
        return _heightfield(self.seed, self.grid_points, self.resolution_m, self.correlation_m, self.amplitude_m)

    def grid_axis(self) -> np.ndarray:
        """(n,) coordinates [m] of the heightfield's grid lines (the same for x and y), centred on 0."""
        n = self.grid_points
        return (np.arange(n) - (n - 1) / 2) * self.resolution_m

    def height(self, x, y) -> np.ndarray:
        """Ground height [m] at horizontal positions (x, y) (arrays broadcast)."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        if self.kind == "slope":
            return math.tan(self.slope_rad) * (x * math.cos(self.uphill_rad) + y * math.sin(self.uphill_rad))
        if self.kind == "clutter":
            return self._clutter_height(x, y)
        if self.kind == "rough":
            return self._rough_height(x, y)
        return np.zeros(np.broadcast(x, y).shape)

    def max_height_over(self, xmin: float, xmax: float, ymin: float, ymax: float) -> float:
        """Highest ground [m] over the horizontal rectangle [xmin, xmax] x [ymin, ymax] (conservative)."""
        if self.kind == "slope":
            xs, ys = np.array([xmin, xmax, xmin, xmax]), np.array([ymin, ymin, ymax, ymax])
            return float(np.max(self.height(xs, ys)))
        if self.kind == "clutter":
            best = 0.0
            for b in self.boxes():
                r = 0.5 * math.hypot(b.sx, b.sy)
                if b.x + r >= xmin and b.x - r <= xmax and b.y + r >= ymin and b.y - r <= ymax:
                    best = max(best, b.h)
            return best
        if self.kind == "rough":
            g, hf = self.grid_axis(), self._cached_heightfield()
            ix = np.flatnonzero((g >= xmin) & (g <= xmax))
            iy = np.flatnonzero((g >= ymin) & (g <= ymax))
            corners = self.height(np.array([xmin, xmax, xmin, xmax]), np.array([ymin, ymin, ymax, ymax]))
            inner = hf[np.ix_(iy, ix)].max() if ix.size and iy.size else -math.inf
            return float(max(inner, float(np.max(corners))))
        return 0.0

    @property
    def base_plane_z(self) -> float:
        """Height [m] of the horizontal plane under the terrain (rough: the heightfield's lowest point)."""
        if self.kind == "rough":
            return float(self._cached_heightfield().min())
        return 0.0

    # -- internals -------------------------------------------------------------------------
    def _cached_heightfield(self) -> np.ndarray:
        key = (self.seed, self.grid_points, self.resolution_m, self.correlation_m, self.amplitude_m)
        hf = _HF_CACHE.get(key)
        if hf is None:
            hf = self.heightfield()
            if len(_HF_CACHE) > 8:
                _HF_CACHE.clear()
            _HF_CACHE[key] = hf
        return hf

    def _rough_height(self, x, y):
        hf = self._cached_heightfield()
        n, res = self.grid_points, self.resolution_m
        half = (n - 1) / 2
        fx = np.clip(x / res + half, 0, n - 1)
        fy = np.clip(y / res + half, 0, n - 1)
        i0x = np.minimum(np.floor(fx).astype(int), n - 2)
        i0y = np.minimum(np.floor(fy).astype(int), n - 2)
        tx, ty = fx - i0x, fy - i0y
        h = ((1 - tx) * (1 - ty) * hf[i0y, i0x] + tx * (1 - ty) * hf[i0y, i0x + 1]
             + (1 - tx) * ty * hf[i0y + 1, i0x] + tx * ty * hf[i0y + 1, i0x + 1])
        outside = (np.abs(x) > half * res) | (np.abs(y) > half * res)
        return np.where(outside, float(hf.min()), h)

    def _clutter_height(self, x, y):
        out = np.zeros(np.broadcast(x, y).shape)
        for b in self.boxes():
            c, s = math.cos(b.yaw_rad), math.sin(b.yaw_rad)
            dx, dy = x - b.x, y - b.y
            lx, ly = c * dx + s * dy, -s * dx + c * dy
            inside = (np.abs(lx) <= b.sx / 2) & (np.abs(ly) <= b.sy / 2)
            out = np.where(inside, np.maximum(out, b.h), out)
        return out


_HF_CACHE: dict = {}


def _heightfield(seed: int, n: int, res: float, corr: float, amp: float) -> np.ndarray:
    rng = np.random.default_rng([seed, 2])
    white = rng.standard_normal((n, n))
    if amp == 0.0:
        return np.zeros((n, n))
    # periodic Gaussian smoothing in the Fourier domain (kernel sigma = corr)
    k = 2 * math.pi * np.fft.fftfreq(n, d=res)
    kx, ky = np.meshgrid(k, k)
    kernel = np.exp(-0.5 * corr * corr * (kx * kx + ky * ky))
    h = np.real(np.fft.ifft2(np.fft.fft2(white) * kernel))
    h -= h.mean()
    std = h.std()
    return h * (amp / std) if std > 0 else np.zeros((n, n))


def parse_spec(spec: str) -> Terrain:
    """A validated Terrain from ``KIND[:VALUE][,key=value...]``.

    VALUE is the kind's main parameter: ``slope:0.17`` (slope_rad),
    ``rough:0.01`` (amplitude_m, RMS), ``clutter:0.02`` (height_max_m); the
    keys are :class:`Terrain` field names, e.g.
    ``rough:0.01,correlation_m=0.05,seed=3`` or ``slope:0.17,uphill_rad=1.57,friction=0.8``.
    """
    if not isinstance(spec, str) or not spec.strip():
        raise ValueError(f"terrain spec must be a non-empty string such as 'slope:0.17', got {spec!r}")
    parts = [p.strip() for p in spec.strip().split(",")]
    head, rest = parts[0], parts[1:]
    kind, _, value = head.partition(":")
    kind = kind.strip().lower()
    if kind not in KINDS:
        raise ValueError(f"terrain spec {spec!r}: kind must be one of {KINDS}, got {kind!r}")
    d: dict = {"kind": kind}
    if value.strip():
        field = SPEC_VALUE_FIELD.get(kind)
        if field is None:
            raise ValueError(f"terrain spec {spec!r}: kind {kind!r} takes no value")
        d[field] = _number(spec, field, value)
    for p in rest:
        k, eq, v = p.partition("=")
        k = k.strip()
        if not eq or not k:
            raise ValueError(f"terrain spec {spec!r}: {p!r} is not key=value")
        if k == "kind":
            raise ValueError(f"terrain spec {spec!r}: the kind goes first")
        d[k] = _number(spec, k, v)
    try:
        return Terrain.from_dict(d)
    except ValueError as e:
        raise ValueError(f"terrain spec {spec!r}: {e}") from None


def _number(spec: str, key: str, text: str):
    t = text.strip()
    try:
        v = float(t)
    except ValueError:
        raise ValueError(f"terrain spec {spec!r}: {key} = {t!r} is not a number") from None
    if key in ("seed", "count"):
        if not v.is_integer():
            raise ValueError(f"terrain spec {spec!r}: {key} = {t!r} must be an integer")
        return int(v)
    return v


def as_terrain(value) -> Terrain:
    """A validated Terrain from a Terrain, a mapping, a spec string or None (flat)."""
    if value is None:
        return Terrain()
    if isinstance(value, str):
        return parse_spec(value)
    return Terrain.from_dict(value)
