"""Robot config: the TOML file of ``docs/robot-config.md`` as frozen dataclasses.

The file is checked against ``schemas/robot.schema.json`` (unknown keys,
types, required keys); names of joints and frames are checked later, against
the URDF, by :mod:`gaitfix.model.robot`.
"""

from __future__ import annotations

import math
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import jsonschema

from gaitfix.errors import ConfigError
from gaitfix.io.inputs import check_regular, not_regular_message
from gaitfix.io.schema import load_schema

SIDES = ("left", "right")
DEFAULT_FRICTION = 0.7


@dataclass(frozen=True)
class LegConfig:
    """One leg as the config declares it.

    Attributes:
        joints: The six joints, hip first, ankle last.
        knee: Knee joint name, or None to find it from the chain.
        sole_link: Link that carries the sole frame.
        sole_offset: Sole frame origin in ``sole_link``'s frame [m], shape (3,).
        sole_rpy: Sole frame rotation in ``sole_link``'s frame [rad], shape (3,).
        sole_rect: ``(x_min, x_max, y_min, y_max)`` of the sole in the sole frame [m].
    """

    joints: tuple[str, ...]
    knee: str | None
    sole_link: str
    sole_offset: tuple[float, float, float]
    sole_rpy: tuple[float, float, float]
    sole_rect: tuple[float, float, float, float]


@dataclass(frozen=True)
class PlaneOverrides:
    """Compensation-model parameters the config sets for one plane (None: identified from the URDF).

    Attributes:
        m_p: Inverted pendulum mass [kg].
        h: Inverted pendulum height [m].
        I: Flywheel inertia [kg·m²].
        C: Body shift per unit flywheel inclination [m/rad].
    """

    m_p: float | None = None
    h: float | None = None
    I: float | None = None  # noqa: E741 (the paper's name)
    C: float | None = None


@dataclass(frozen=True)
class CompensationConfig:
    """The ``[compensation]`` section: limits, stabiliser gains, divergence bounds.

    Attributes:
        margin: The support polygon is shrunk by this [m] for the moment limits.
        friction_margin: The friction limit is ``(1 − friction_margin) μ F_z``.
        pendulum_frequency: Closed-loop natural frequency of the pendulum stabiliser [rad/s].
        pendulum_damping: Its damping ratio.
        pendulum_integral: Its integral pole [rad/s] (0: a PD).
        flywheel_frequency: Closed-loop natural frequency of the flywheel stabiliser [rad/s].
        flywheel_damping: Its damping ratio.
        max_pendulum: Divergence bound on a pendulum's displacement [m].
        max_flywheel: Divergence bound on a flywheel's inclination [rad].
        sagittal: Parameter overrides for the sagittal plane.
        lateral: Parameter overrides for the lateral plane.
        pattern_model: The approximate model this robot's patterns come from, for the knee stage
            (:data:`~gaitfix.compensation.options.PATTERN_MODELS`; ``--pattern-model`` overrides it).
    """

    margin: float = 0.005
    friction_margin: float = 0.02
    pendulum_frequency: float = 3.0
    pendulum_damping: float = 1.0
    pendulum_integral: float = 1.5
    flywheel_frequency: float = 3.0
    flywheel_damping: float = 1.0
    max_pendulum: float = 0.15
    max_flywheel: float = 0.35
    sagittal: PlaneOverrides = PlaneOverrides()
    lateral: PlaneOverrides = PlaneOverrides()
    pattern_model: str = "auto"


@dataclass(frozen=True)
class RobotConfig:
    """A parsed robot config.

    Attributes:
        source: The TOML file.
        name: Robot name (None: the URDF's).
        urdf: Resolved URDF path.
        package_dirs: Folders resolving ``package://`` (config first, then ROS_PACKAGE_PATH).
        root_joint: ``"free-flyer"`` or ``"urdf"``.
        legs: ``{"left": LegConfig, "right": LegConfig}``.
        body_rpy: The body frame's rotation in the root link's frame [rad]
            (:mod:`gaitfix.model.body_frame`; zero: the root link's axes).
        friction: Coulomb friction coefficient.
        posture: Nominal angles of non-leg joints [rad].
        body_height: Standard posture root height [m], or None for the default.
        foot_spacing: Standard posture sole spacing [m], or None for the default.
        compensation: The ``[compensation]`` section.
        replay: The ``[replay]`` section's keys as given (overrides of
            :func:`gaitfix.replay.settings.replay_settings`'s defaults; checked by the schema).
    """

    source: Path
    name: str | None
    urdf: Path
    package_dirs: tuple[Path, ...]
    root_joint: str
    legs: dict[str, LegConfig]
    body_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    friction: float = DEFAULT_FRICTION
    posture: dict[str, float] = field(default_factory=dict)
    body_height: float | None = None
    foot_spacing: float | None = None
    compensation: CompensationConfig = CompensationConfig()
    replay: dict[str, float | bool] = field(default_factory=dict)


def _check_schema(raw: dict, source: str) -> None:
    validator = jsonschema.Draft202012Validator(load_schema("robot"))
    error = min(validator.iter_errors(raw), key=lambda e: list(e.absolute_path), default=None)
    if error is None:
        return
    key = ".".join(str(p) for p in error.absolute_path) or None
    if error.validator == "additionalProperties":
        section = _schema_section(error.absolute_path)
        unknown = sorted(set(error.instance) - set(error.schema.get("properties", {})))
        valid = ", ".join(error.schema.get("properties", {}))
        key = ".".join([*map(str, error.absolute_path), unknown[0]])
        raise ConfigError(f"unknown key{section}; valid keys here: {valid}", source, key)
    if error.validator == "required":
        missing = error.message.split("'")[1]
        key = ".".join([*map(str, error.absolute_path), missing])
        raise ConfigError("required key is missing", source, key)
    raise ConfigError(error.message, source, key)


def _check_finite(value, source: str, key: str = "") -> None:
    """Raise ConfigError naming the key of the first NaN or infinite number in a parsed config (TOML writes
    them ``nan``, ``inf``; no key of a robot config takes one)."""
    if isinstance(value, dict):
        for name, item in value.items():
            _check_finite(item, source, f"{key}.{name}" if key else name)
    elif isinstance(value, list):
        for index, item in enumerate(value):
            _check_finite(item, source, f"{key}.{index}")
    elif isinstance(value, float) and not math.isfinite(value):
        raise ConfigError(f"{value} is not a finite number", source, key)


def _schema_section(path) -> str:
    return f" in [{'.'.join(map(str, path))}]" if path else ""


def resolve_package_uri(uri: str, package_dirs: tuple[Path, ...], source: str) -> Path:
    """Turn ``package://pkg/rel/path`` into a file path.

    Looks for ``<dir>/pkg/rel/path`` and ``<dir>/rel/path`` in each of
    ``package_dirs`` in order.
    """
    rest = uri.removeprefix("package://")
    package, _, relative = rest.partition("/")
    for directory in package_dirs:
        for candidate in (directory / package / relative, directory / relative):
            if candidate.exists():
                return candidate.resolve()
    searched = ", ".join(str(d) for d in package_dirs) or "none"
    raise ConfigError(
        f"cannot resolve {uri}: not found in package_dirs or ROS_PACKAGE_PATH (searched: {searched})",
        source,
        "robot.urdf",
    )


def load_config(path: str | os.PathLike) -> RobotConfig:
    """Read and check a robot config TOML file.

    Raises:
        ConfigError: unreadable TOML, unknown or missing key, wrong type; the config or its URDF not a
            regular file (a FIFO, a device: :mod:`gaitfix.io.inputs`).
    """
    path = Path(path)
    source = str(path)
    check_regular(path, lambda kind: ConfigError(not_regular_message(kind), source))
    try:
        raw = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError("file not found", source) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read: {exc}", source) from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"not valid TOML: {exc}", source) from None
    _check_schema(raw, source)
    _check_finite(raw, source)

    base = path.parent
    robot = raw["robot"]
    package_dirs = tuple((base / d).resolve() for d in robot.get("package_dirs", []))
    package_dirs += tuple(Path(d) for d in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if d)
    urdf = robot["urdf"]
    urdf_path = (
        resolve_package_uri(urdf, package_dirs, source) if urdf.startswith("package://") else (base / urdf).resolve()
    )
    check_regular(urdf_path, lambda kind: ConfigError(f"URDF {urdf_path}: {not_regular_message(kind)}", source,
                                                      "robot.urdf"))
    legs = {side: _leg(raw["legs"][side]) for side in SIDES}
    standard = raw.get("standard", {})
    return RobotConfig(
        source=path,
        name=robot.get("name"),
        urdf=urdf_path,
        package_dirs=package_dirs,
        root_joint=robot.get("root_joint", "free-flyer"),
        legs=legs,
        body_rpy=tuple(float(v) for v in robot.get("body_rpy", (0.0, 0.0, 0.0))),
        friction=float(raw.get("contact", {}).get("friction", DEFAULT_FRICTION)),
        posture={k: float(v) for k, v in raw.get("posture", {}).items()},
        body_height=standard.get("body_height"),
        foot_spacing=standard.get("foot_spacing"),
        compensation=_compensation(raw.get("compensation", {})),
        replay=dict(raw.get("replay", {})),
    )


def _leg(raw: dict) -> LegConfig:
    return LegConfig(
        joints=tuple(raw["joints"]),
        knee=raw.get("knee"),
        sole_link=raw["sole_link"],
        sole_offset=tuple(float(v) for v in raw.get("sole_offset", (0.0, 0.0, 0.0))),
        sole_rpy=tuple(float(v) for v in raw.get("sole_rpy", (0.0, 0.0, 0.0))),
        sole_rect=tuple(float(v) for v in raw["sole_rect"]),
    )


def _compensation(raw: dict) -> CompensationConfig:
    planes = {plane: PlaneOverrides(**raw.get(plane, {})) for plane in ("sagittal", "lateral")}
    words = {k: raw[k] for k in ("pattern_model",) if k in raw}
    scalars = {k: float(v) for k, v in raw.items() if k not in planes and k not in words}
    return CompensationConfig(**scalars, **planes, **words)
