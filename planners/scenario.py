"""The mission model (thesis sec. 1.3): UAVs with start/target poses, and threats.

A :class:`Scenario` holds N :class:`UAV` specifications (start and target pose,
speed, curvature bound, safety and sensor radii; thesis eq. 1.3.1 with
``R_r >> R_s``) and a tuple of stationary threats (thesis sec. 5.1): axis-aligned
rectangles and circles in 2D, boxes and vertical cylinders in 3D. A threat with
``known=False`` is a pop-up threat, revealed only when a UAV senses it.

Every threat gives a vectorized *signed distance* (negative inside), so the
safety-region inclusion test of thesis eq. 5.1.1 becomes
``threat.distance(r(s)) - R_s < 0`` for some ``s``.

File schema (TOML or JSON, the same keys; angles in radians)::

    name = "thesis-dubins-2d"      # optional
    family = "dubins"              # optional hint: the family the scenario is meant for
    dim = 2                        # optional, inferred from the first start pose

    [[uavs]]
    start = [0.0, 0.0, 0.0]        # 2D: x, y, heading;  3D: x, y, z, heading, climb
    target = [30.0, 5.0, 0.5]
    speed = 1.0                    # optional fields, defaults as in UAV
    kappa_max = 0.8333
    safety_radius = 2.5
    sensor_radius = 25.0
    # tau_max, max_climb, sigma_max: optional

    [[threats]]
    type = "rect"                  # rect | circle (2D), box | cylinder (3D)
    lo = [10.0, -2.0]              # rect/box: lo, hi;  circle: center, radius
    hi = [14.0, 3.0]               # cylinder: center = [x, y], radius, z_lo, z_hi
    known = true                   # optional, default true

Validation errors name the offending field, e.g.
``uavs[2].start: expected 3 numbers (x, y, heading)``.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, fields
from pathlib import Path as FsPath
from typing import Any

import numpy as np

from .base import Limits, Pose2D, Pose3D, as_pose2d, as_pose3d, check_finite, check_positive
from .files import atomic_write_bytes

try:  # Python >= 3.11
    import tomllib as _toml
except ModuleNotFoundError:  # pragma: no cover - 3.10 fallback
    try:
        import tomli as _toml  # type: ignore[no-redef]
    except ModuleNotFoundError:
        _toml = None  # type: ignore[assignment]

_POSE_HINT = {2: "3 numbers (x, y, heading)", 3: "5 numbers (x, y, z, heading, climb)"}


def _pose_dim(p: Any) -> int | None:
    """2 or 3 from a pose object or a sequence's length, None when neither."""
    if isinstance(p, Pose2D):
        return 2
    if isinstance(p, Pose3D):
        return 3
    try:
        n = len(p)
    except TypeError:
        return None
    return {3: 2, 4: 3, 5: 3}.get(n)


def _to_pose(name: str, p: Any, dim: int | None = None) -> Pose2D | Pose3D:
    d = _pose_dim(p) if dim is None else dim
    if d is None or (dim is not None and _pose_dim(p) != dim):
        hint = _POSE_HINT[dim] if dim else "a Pose2D/Pose3D or 3 or 5 numbers"
        raise ValueError(f"{name}: expected {hint}, got {p!r}")
    try:
        return as_pose2d(p, name) if d == 2 else as_pose3d(p, name)
    except ValueError as e:
        msg = str(e)
        raise ValueError(msg if msg.startswith(name) else f"{name}: {msg}") from None


def _opt_positive(name: str, v: Any) -> float | None:
    return None if v is None else check_positive(name, v)


# --------------------------------------------------------------------------- UAV


@dataclass(frozen=True)
class UAV:
    """One vehicle: start and target poses (tuples accepted) and its capabilities.

    ``kappa_max`` bounds the curvature (thesis eq. 4.1.1), ``safety_radius`` is
    R_s of the safety circle/sphere and ``sensor_radius`` R_r of the com-sphere
    (thesis sec. 1.3, R_r > R_s). ``tau_max``, ``max_climb`` (3D) and
    ``sigma_max`` (clothoid sharpness) are optional bounds passed to
    :attr:`limits`.
    """

    start: Pose2D | Pose3D
    target: Pose2D | Pose3D
    speed: float = 1.0
    kappa_max: float = 1.0
    safety_radius: float = 1.5
    sensor_radius: float = 20.0
    tau_max: float | None = None
    max_climb: float | None = None
    sigma_max: float | None = None

    def __post_init__(self) -> None:
        start = _to_pose("start", self.start)
        target = _to_pose("target", self.target, _pose_dim(start))
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "target", target)
        for f in ("speed", "kappa_max", "safety_radius", "sensor_radius"):
            object.__setattr__(self, f, check_positive(f, getattr(self, f)))
        for f in ("tau_max", "sigma_max"):
            object.__setattr__(self, f, _opt_positive(f, getattr(self, f)))
        mc = _opt_positive("max_climb", self.max_climb)
        if mc is not None and mc >= math.pi / 2:
            raise ValueError(f"max_climb must lie in (0, pi/2), got {self.max_climb!r}")
        object.__setattr__(self, "max_climb", mc)
        if self.sensor_radius <= self.safety_radius:
            raise ValueError(f"sensor_radius must exceed safety_radius ({self.safety_radius}), "
                             f"got {self.sensor_radius!r}")

    @property
    def dim(self) -> int:
        return 2 if isinstance(self.start, Pose2D) else 3

    @property
    def limits(self) -> Limits:
        """The flight envelope as :class:`~unison.planners.base.Limits`."""
        return Limits(kappa_max=self.kappa_max, sigma_max=self.sigma_max,
                      tau_max=self.tau_max, climb_max=self.max_climb)

    def to_dict(self) -> dict:
        d: dict[str, Any] = {"start": list(self.start), "target": list(self.target)}
        for f in ("speed", "kappa_max", "safety_radius", "sensor_radius",
                  "tau_max", "max_climb", "sigma_max"):
            v = getattr(self, f)
            if v is not None:
                d[f] = v
        return d


# --------------------------------------------------------------------------- threats


def _vec(name: str, v: Any, n: int) -> tuple[float, ...]:
    try:
        vals = [float(x) for x in v]
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected {n} numbers, got {v!r}") from None
    if len(vals) != n or not all(math.isfinite(x) for x in vals):
        raise ValueError(f"{name}: expected {n} finite numbers, got {v!r}")
    return tuple(vals)


def _points(points: Any, dim: int) -> np.ndarray:
    try:
        p = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"points must be an array of shape (n, {dim})") from None
    if p.ndim == 1 and p.size == dim:
        p = p[None, :]
    if p.ndim != 2 or p.shape[1] < dim:
        raise ValueError(f"points must have shape (n, {dim}), got {p.shape}")
    p = p[:, :dim]
    if not np.all(np.isfinite(p)):
        raise ValueError("points must contain only finite numbers")
    return p


def _box_sdf(p: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Exact signed distance to an axis-aligned box: Euclidean outside, minus the
    distance to the nearest face inside."""
    c, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    q = np.abs(p - c) - half
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
    inside = np.minimum(q.max(axis=1), 0.0)
    return outside + inside


class _Threat:
    known: bool
    dim: int
    type: str

    def distance(self, points: Any) -> np.ndarray:  # pragma: no cover - interface
        raise NotImplementedError

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - interface
        raise NotImplementedError

    def to_dict(self) -> dict:
        d: dict[str, Any] = {"type": self.type}
        for f in fields(self):  # type: ignore[arg-type]
            v = getattr(self, f.name)
            d[f.name] = list(v) if isinstance(v, tuple) else v
        return d


def _check_lo_hi(lo: tuple, hi: tuple) -> None:
    for k, (a, b) in enumerate(zip(lo, hi)):
        if not b > a:
            raise ValueError(f"hi[{k}] must exceed lo[{k}], got lo={lo}, hi={hi}")


@dataclass(frozen=True)
class Rect(_Threat):
    """Axis-aligned rectangle ``lo <= (x, y) <= hi`` (thesis eq. 5.1.2)."""

    lo: tuple[float, float]
    hi: tuple[float, float]
    known: bool = True
    dim = 2
    type = "rect"

    def __post_init__(self) -> None:
        object.__setattr__(self, "lo", _vec("lo", self.lo, 2))
        object.__setattr__(self, "hi", _vec("hi", self.hi, 2))
        _check_lo_hi(self.lo, self.hi)
        object.__setattr__(self, "known", bool(self.known))

    def distance(self, points: Any) -> np.ndarray:
        """Signed distance of ``points`` (n, 2) to the rectangle, negative inside."""
        return _box_sdf(_points(points, 2), np.array(self.lo), np.array(self.hi))

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self.lo), np.array(self.hi)


@dataclass(frozen=True)
class Circle(_Threat):
    """Disc of ``radius`` about ``center`` (x, y)."""

    center: tuple[float, float]
    radius: float
    known: bool = True
    dim = 2
    type = "circle"

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _vec("center", self.center, 2))
        object.__setattr__(self, "radius", check_positive("radius", self.radius))
        object.__setattr__(self, "known", bool(self.known))

    def distance(self, points: Any) -> np.ndarray:
        """Signed distance of ``points`` (n, 2) to the disc, negative inside."""
        p = _points(points, 2)
        return np.linalg.norm(p - np.array(self.center), axis=1) - self.radius

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        c = np.array(self.center)
        return c - self.radius, c + self.radius


@dataclass(frozen=True)
class Box(_Threat):
    """Axis-aligned box ``lo <= (x, y, z) <= hi``."""

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    known: bool = True
    dim = 3
    type = "box"

    def __post_init__(self) -> None:
        object.__setattr__(self, "lo", _vec("lo", self.lo, 3))
        object.__setattr__(self, "hi", _vec("hi", self.hi, 3))
        _check_lo_hi(self.lo, self.hi)
        object.__setattr__(self, "known", bool(self.known))

    def distance(self, points: Any) -> np.ndarray:
        """Signed distance of ``points`` (n, 3) to the box, negative inside."""
        return _box_sdf(_points(points, 3), np.array(self.lo), np.array(self.hi))

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self.lo), np.array(self.hi)


@dataclass(frozen=True)
class Cylinder(_Threat):
    """Vertical cylinder: disc of ``radius`` about ``center`` (x, y), from ``z_lo``
    to ``z_hi``."""

    center: tuple[float, float]
    radius: float
    z_lo: float
    z_hi: float
    known: bool = True
    dim = 3
    type = "cylinder"

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _vec("center", self.center, 2))
        object.__setattr__(self, "radius", check_positive("radius", self.radius))
        object.__setattr__(self, "z_lo", check_finite("z_lo", self.z_lo))
        object.__setattr__(self, "z_hi", check_finite("z_hi", self.z_hi))
        if not self.z_hi > self.z_lo:
            raise ValueError(f"z_hi must exceed z_lo, got z_lo={self.z_lo}, z_hi={self.z_hi}")
        object.__setattr__(self, "known", bool(self.known))

    def distance(self, points: Any) -> np.ndarray:
        """Signed distance of ``points`` (n, 3) to the solid cylinder, negative inside
        (the box formula in the (radial, vertical) half-plane)."""
        p = _points(points, 3)
        dr = np.linalg.norm(p[:, :2] - np.array(self.center), axis=1) - self.radius
        dz = np.abs(p[:, 2] - 0.5 * (self.z_lo + self.z_hi)) - 0.5 * (self.z_hi - self.z_lo)
        q = np.stack([dr, dz], axis=1)
        return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        c, r = self.center, self.radius
        return (np.array([c[0] - r, c[1] - r, self.z_lo]),
                np.array([c[0] + r, c[1] + r, self.z_hi]))


Threat = Rect | Circle | Box | Cylinder
THREAT_TYPES: dict[str, type] = {"rect": Rect, "circle": Circle, "box": Box,
                                 "cylinder": Cylinder}


def threat_from_dict(d: Any, name: str = "threat") -> Threat:
    """Build a threat from ``{"type": ..., <fields>}``; errors name ``name.field``."""
    if not isinstance(d, dict):
        raise ValueError(f"{name}: expected a table with a 'type' key, got {d!r}")
    t = d.get("type")
    if t not in THREAT_TYPES:
        raise ValueError(f"{name}.type: expected one of {sorted(THREAT_TYPES)}, got {t!r}")
    cls = THREAT_TYPES[t]
    allowed = {f.name for f in fields(cls)}
    extra = set(d) - allowed - {"type"}
    if extra:
        raise ValueError(f"{name}: unknown field(s) {sorted(extra)} for type {t!r}")
    missing = {f.name for f in fields(cls) if f.name != "known"} - set(d)
    if missing:
        raise ValueError(f"{name}.{sorted(missing)[0]}: missing")
    if "known" in d and not isinstance(d["known"], bool):
        raise ValueError(f"{name}.known: expected true or false, got {d['known']!r}")
    try:
        return cls(**{k: v for k, v in d.items() if k != "type"})
    except ValueError as e:
        raise ValueError(f"{name}.{e}") from None


# --------------------------------------------------------------------------- scenario

_UAV_KEYS = {f.name for f in fields(UAV)}


def uav_from_dict(d: Any, name: str = "uav", dim: int | None = None) -> UAV:
    """Build a :class:`UAV` from a mapping; errors name ``name.field``."""
    if not isinstance(d, dict):
        raise ValueError(f"{name}: expected a table, got {d!r}")
    extra = set(d) - _UAV_KEYS
    if extra:
        raise ValueError(f"{name}: unknown field(s) {sorted(extra)}")
    for k in ("start", "target"):
        if k not in d:
            raise ValueError(f"{name}.{k}: missing")
    dim = dim or _pose_dim(d["start"])
    if dim is None:
        raise ValueError(f"{name}.start: expected 3 numbers (x, y, heading) or 5 numbers "
                         f"(x, y, z, heading, climb), got {d['start']!r}")
    start = _to_pose(f"{name}.start", d["start"], dim)
    target = _to_pose(f"{name}.target", d["target"], dim)
    kw = {k: v for k, v in d.items() if k not in ("start", "target")}
    for k, v in kw.items():
        if isinstance(v, bool) or not (v is None or isinstance(v, (int, float))):
            raise ValueError(f"{name}.{k}: expected a number, got {v!r}")
    try:
        return UAV(start, target, **kw)
    except ValueError as e:
        raise ValueError(f"{name}.{e}") from None


@dataclass(frozen=True)
class Scenario:
    """N UAVs and the threats of their airspace (thesis eq. 1.3.1 / 5.0.1).

    ``uavs`` and ``threats`` are stored as tuples; all share one dimension.
    ``name`` and ``family`` (the curve family the scenario is meant for) are
    optional descriptive fields.
    """

    uavs: tuple[UAV, ...]
    threats: tuple[Threat, ...] = ()
    name: str = ""
    family: str | None = None
    _dim: int = field(init=False, repr=False, compare=False, default=2)

    def __post_init__(self) -> None:
        try:
            uavs = tuple(self.uavs)
            threats = tuple(self.threats)
        except TypeError:
            raise ValueError("uavs and threats must be sequences") from None
        if not uavs:
            raise ValueError("uavs must contain at least one UAV")
        for k, u in enumerate(uavs):
            if not isinstance(u, UAV):
                raise ValueError(f"uavs[{k}]: expected a UAV, got {type(u).__name__}")
        dim = uavs[0].dim
        for k, u in enumerate(uavs):
            if u.dim != dim:
                raise ValueError(f"uavs[{k}].start: expected {_POSE_HINT[dim]} "
                                 f"(all UAVs share dim {dim})")
        for k, t in enumerate(threats):
            if not isinstance(t, (Rect, Circle, Box, Cylinder)):
                raise ValueError(f"threats[{k}]: expected Rect, Circle, Box or Cylinder, "
                                 f"got {type(t).__name__}")
            if t.dim != dim:
                raise ValueError(f"threats[{k}]: a {t.type} is {t.dim}D but the UAVs are "
                                 f"{dim}D")
        if not isinstance(self.name, str):
            raise ValueError(f"name must be a string, got {self.name!r}")
        if self.family is not None and not isinstance(self.family, str):
            raise ValueError(f"family must be a string or None, got {self.family!r}")
        object.__setattr__(self, "uavs", uavs)
        object.__setattr__(self, "threats", threats)
        object.__setattr__(self, "_dim", dim)

    @property
    def dim(self) -> int:
        return self._dim

    @property
    def n_uavs(self) -> int:
        return len(self.uavs)

    @property
    def safety_radii(self) -> np.ndarray:
        return np.array([u.safety_radius for u in self.uavs])

    @property
    def known_threats(self) -> tuple[Threat, ...]:
        return tuple(t for t in self.threats if t.known)

    @property
    def popup_threats(self) -> tuple[Threat, ...]:
        return tuple(t for t in self.threats if not t.known)

    # -- serialization ---------------------------------------------------------------

    def to_dict(self) -> dict:
        d: dict[str, Any] = {}
        if self.name:
            d["name"] = self.name
        if self.family:
            d["family"] = self.family
        d["dim"] = self.dim
        d["uavs"] = [u.to_dict() for u in self.uavs]
        d["threats"] = [t.to_dict() for t in self.threats]
        return d

    @classmethod
    def from_dict(cls, d: Any) -> Scenario:
        """Inverse of :meth:`to_dict`; errors name the field (``uavs[2].start: ...``)."""
        if not isinstance(d, dict):
            raise ValueError(f"scenario: expected a table, got {type(d).__name__}")
        extra = set(d) - {"name", "family", "dim", "uavs", "threats"}
        if extra:
            raise ValueError(f"scenario: unknown field(s) {sorted(extra)}")
        uavs = d.get("uavs")
        if not isinstance(uavs, list) or not uavs:
            raise ValueError("uavs: expected a non-empty list of UAV tables")
        dim = d.get("dim")
        if dim is not None and dim not in (2, 3):
            raise ValueError(f"dim: expected 2 or 3, got {dim!r}")
        if dim is None and isinstance(uavs[0], dict):
            dim = _pose_dim(uavs[0].get("start"))
        built = [uav_from_dict(u, f"uavs[{k}]", dim) for k, u in enumerate(uavs)]
        threats = d.get("threats", [])
        if not isinstance(threats, list):
            raise ValueError("threats: expected a list of threat tables")
        ts = [threat_from_dict(t, f"threats[{k}]") for k, t in enumerate(threats)]
        name = d.get("name", "")
        if not isinstance(name, str):
            raise ValueError(f"name: expected a string, got {name!r}")
        family = d.get("family")
        if family is not None and not isinstance(family, str):
            raise ValueError(f"family: expected a string, got {family!r}")
        return cls(tuple(built), tuple(ts), name=name, family=family)

    def save(self, path: str | FsPath) -> FsPath:
        """Write to ``.toml`` or ``.json`` (by suffix); returns the path.

        The text goes to a temporary file in the same folder, renamed over ``path``
        once complete, so an interrupted save leaves the previous file (or none),
        never a truncated one. Another suffix raises ``ValueError``."""
        p = FsPath(path)
        suffix = p.suffix.lower()
        if suffix == ".json":
            text = json.dumps(self.to_dict(), indent=2) + "\n"
        elif suffix == ".toml":
            text = _dump_toml(self.to_dict())
        else:
            raise ValueError(f"path must end in .toml or .json, got {str(path)!r}")
        return atomic_write_bytes(p, text.encode("utf-8"))

    @classmethod
    def load(cls, path: str | FsPath) -> Scenario:
        """Read a ``.toml`` or ``.json`` scenario file (schema in the module docstring).

        A damaged file (not UTF-8 text, not valid JSON / TOML, truncated) or one of
        another schema (unknown or missing fields, wrong types) raises ``ValueError``
        saying which; a missing file raises ``FileNotFoundError``."""
        p = FsPath(path)
        suffix = p.suffix.lower()
        if suffix not in (".toml", ".json"):
            raise ValueError(f"path must end in .toml or .json, got {str(path)!r}")
        try:
            text = p.read_text(encoding="utf-8")
        except UnicodeDecodeError as e:
            raise ValueError(f"{p}: not a text scenario file (damaged?): {e}") from None
        if suffix == ".json":
            try:
                data = json.loads(text)
            except json.JSONDecodeError as e:
                raise ValueError(f"{p}: not valid JSON: {e}") from None
        else:
            if _toml is None:  # pragma: no cover
                raise ValueError("reading TOML needs Python >= 3.11 or the tomli package")
            try:
                data = _toml.loads(text)
            except _toml.TOMLDecodeError as e:
                raise ValueError(f"{p}: not valid TOML: {e}") from None
        return cls.from_dict(data)


# --------------------------------------------------------------------------- TOML writer


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)  # shortest round-trip form; finite by validation
    if isinstance(v, str):
        return json.dumps(v)  # TOML basic strings share JSON's escapes
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise ValueError(f"cannot write {type(v).__name__} to TOML")


def _dump_toml(d: dict) -> str:
    """TOML for the scenario schema: scalars first, then arrays of tables."""
    lines = [f"{k} = {_toml_value(v)}" for k, v in d.items() if not isinstance(v, list)
             or (v and not isinstance(v[0], dict))]
    for k, v in d.items():
        if isinstance(v, list) and (not v or isinstance(v[0], dict)):
            for item in v:
                lines += ["", f"[[{k}]]"]
                lines += [f"{kk} = {_toml_value(vv)}" for kk, vv in item.items()]
    return "\n".join(lines) + "\n"
