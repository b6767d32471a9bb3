"""Finding a foot's sole frame and sole rectangle from its URDF geometry (for ``gaitfix init-robot``).

The foot is every link rigidly attached to the ankle joint. Its collision
shapes (or, without any, its visual ones) become points in the root frame
at q = 0: a box's 8 corners, a cylinder's two end circles (32 points each),
a sphere's lowest point (where it touches the ground), a mesh's vertices.

- **Sole frame**: a link of the foot named like a sole (``*sole*``) if there
  is one, else a frame on the foot link below the ankle at the lowest point.
  Either way it is made level at q = 0 (``sole_rpy``: the URDF's zero
  configuration is taken as feet flat, x forward).
- **Sole rectangle**: the *footprint* is the points within
  :data:`FOOTPRINT_HEIGHT` of the lowest one (a flat sole with its rounded
  edges); the rectangle is the largest axis-aligned one inside the
  footprint's convex hull, so the support polygon never claims ground the
  foot does not cover.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from gaitfix.errors import ConfigError
from gaitfix.geometry.polygons import chord, convex_hull
from gaitfix.model.config import resolve_package_uri

FOOTPRINT_HEIGHT = 0.01
"""Points this far [m] above the lowest one still belong to the footprint."""
CIRCLE_POINTS = 32
MIN_SOLE_SIZE = 0.01
"""A footprint narrower than this [m] (a line or point contact) is widened to it."""
MAX_SOLE_GAP = 0.005
"""A named sole link farther than this [m] from the foot's lowest point gets a CHECK."""


@dataclass(frozen=True)
class FoundSole:
    """A sole as ``[legs.<side>]`` writes it, with how each value was found.

    Attributes:
        sole_link: Link carrying the sole frame.
        sole_offset: Sole frame origin in ``sole_link``'s frame [m], shape (3,).
        sole_rpy: Sole frame rotation in ``sole_link``'s frame [rad], shape (3,).
        sole_rect: ``(x_min, x_max, y_min, y_max)`` in the sole frame [m].
        position: Sole frame origin at q = 0 in the root frame [m], shape (3,).
        frame_note: How the sole frame was chosen.
        rect_note: What the rectangle came from.
        warnings: What the user must check (unreadable meshes, placeholders).
    """

    sole_link: str
    sole_offset: tuple[float, float, float]
    sole_rpy: tuple[float, float, float]
    sole_rect: tuple[float, float, float, float]
    position: np.ndarray
    frame_note: str
    rect_note: str
    warnings: tuple[str, ...]


class MeshResolver:
    """Finds mesh files of a URDF: ``package://`` from the URDF's ancestor folders or ROS_PACKAGE_PATH.

    Attributes:
        used_dirs: The folders that resolved a ``package://`` URI (the config's ``package_dirs``).
    """

    def __init__(self, urdf: Path, ros_dirs: tuple[Path, ...] = ()):
        self.urdf = urdf
        self.search = (*urdf.resolve().parents, *ros_dirs)
        self.used_dirs: list[Path] = []

    def resolve(self, filename: str) -> Path | None:
        """The mesh file, or None when it cannot be found."""
        if filename.startswith("package://"):
            package = filename.removeprefix("package://").partition("/")[0]
            # the ROS layout first (a folder holding the package), then any folder holding the path
            for directory in sorted(self.search, key=lambda d: not (d / package).is_dir()):
                try:
                    path = resolve_package_uri(filename, (directory,), str(self.urdf))
                except ConfigError:
                    continue
                if directory not in self.used_dirs:
                    self.used_dirs.append(directory)
                return path
            return None
        path = Path(filename.removeprefix("file://"))
        path = path if path.is_absolute() else self.urdf.parent / path
        return path if path.is_file() else None


def geometry_points(geometry, pose: np.ndarray, resolver: MeshResolver) -> tuple[np.ndarray, str]:
    """One URDF geometry's points in the root frame [m], shape (N, 3), and what it is.

    Args:
        geometry: A ``yourdfpy.Geometry``.
        pose: Its frame in the root frame, homogeneous (4, 4).
        resolver: Finds mesh files.

    Raises:
        ValueError: a mesh that cannot be found or read (the message says which).
    """
    rotation, origin = pose[:3, :3], pose[:3, 3]
    if geometry.box is not None:
        half = np.asarray(geometry.box.size, float) / 2
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
        return corners @ rotation.T + origin, "box {:g} x {:g} x {:g} m".format(*geometry.box.size)
    if geometry.cylinder is not None:
        r, length = geometry.cylinder.radius, geometry.cylinder.length
        angles = np.linspace(0, 2 * np.pi, CIRCLE_POINTS, endpoint=False)
        ring = np.column_stack([r * np.cos(angles), r * np.sin(angles), np.zeros_like(angles)])
        local = np.vstack([ring + [0, 0, -length / 2], ring + [0, 0, length / 2]])
        return local @ rotation.T + origin, f"cylinder r {r:g} m, length {length:g} m"
    if geometry.sphere is not None:
        return (origin - [0, 0, geometry.sphere.radius])[None], f"sphere r {geometry.sphere.radius:g} m"
    if geometry.mesh is not None:
        import trimesh

        name = Path(geometry.mesh.filename).name
        path = resolver.resolve(geometry.mesh.filename)
        if path is None:
            raise ValueError(f"mesh {geometry.mesh.filename} not found (give its package folder in ROS_PACKAGE_PATH)")
        try:
            vertices = np.asarray(trimesh.load(path, force="mesh").vertices, float)
        except Exception as exc:  # trimesh raises many types for unreadable or unsupported files
            raise ValueError(f"mesh {name} could not be read ({type(exc).__name__}: {exc})") from None
        if len(vertices) == 0:
            raise ValueError(f"mesh {name} has no vertices")
        if path.suffix.lower() == ".dae":
            vertices = vertices @ collada_up(path).T
        scale = np.broadcast_to(np.asarray(geometry.mesh.scale if geometry.mesh.scale is not None else 1.0, float), 3)
        return (vertices * scale) @ rotation.T + origin, f"mesh {name}"
    raise ValueError("geometry without box, cylinder, sphere or mesh")


COLLADA_UP = {
    "X_UP": np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]),
    "Y_UP": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),
    "Z_UP": np.eye(3),
}
"""Rotation turning a Collada file's up axis into the URDF's z, per ``<asset><up_axis>``."""


def collada_up(path: Path) -> np.ndarray:
    """The rotation (3, 3) that puts a Collada (.dae) mesh's ``up_axis`` on z, as ROS's mesh loaders do.

    trimesh returns the file's coordinates as they are; a ``Y_UP`` file (the
    Collada default, e.g. iCub's feet) then lies on its side.
    """
    import xml.etree.ElementTree as ET

    try:
        for _, element in ET.iterparse(path):
            tag = element.tag.rpartition("}")[2]
            if tag == "up_axis":
                return COLLADA_UP.get((element.text or "").strip(), np.eye(3))
            if tag == "asset":
                break
    except (OSError, ET.ParseError):
        return np.eye(3)  # trimesh has read it: keep its coordinates
    return COLLADA_UP["Y_UP"]  # the Collada default


def inscribed_rectangle(points: np.ndarray) -> tuple[float, float, float, float]:
    """The largest axis-aligned rectangle inside the convex hull of 2D ``points`` (N, 2) [m].

    For given x ends ``x0 < x1`` the hull's lower boundary is convex and its
    upper one concave, so the widest y interval over ``[x0, x1]`` is the
    intersection of the chords at ``x0`` and ``x1``. The ends are searched
    among the hull's vertices and a 1/200 grid of its x range. A degenerate
    hull (a line or a point) gives its bounding box.
    """
    hull = convex_hull(points)
    lo, hi = points.min(axis=0), points.max(axis=0)
    if len(hull) < 3:
        return float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])
    xs = np.unique(np.concatenate([hull[:, 0], np.linspace(lo[0], hi[0], 201)]))
    chords = np.array([chord(hull, 1, x) or (np.nan, np.nan) for x in xs])
    y0 = np.maximum.outer(chords[:, 0], chords[:, 0])
    y1 = np.minimum.outer(chords[:, 1], chords[:, 1])
    area = np.nan_to_num((xs[None, :] - xs[:, None]) * np.clip(y1 - y0, 0.0, None), nan=-1.0)
    area[np.tril_indices(len(xs))] = -1.0
    i, j = np.unravel_index(np.argmax(area), area.shape)
    return float(xs[i]), float(xs[j]), float(y0[i, j]), float(y1[i, j])


def _at_least(rect: tuple[float, float, float, float], size: float) -> tuple[float, float, float, float]:
    """``rect`` widened about its centre to at least ``size`` [m] along x and y."""
    bounds = []
    for low, high in (rect[:2], rect[2:]):
        grow = max(0.0, size - (high - low)) / 2
        bounds += [low - grow, high + grow]
    return tuple(bounds)


def foot_points(urdf_links: dict, model: pin.Model, data: pin.Data, ankle_id: int, resolver: MeshResolver):
    """Points of the foot's collision shapes (visual ones if it has none) in the root frame.

    Returns:
        ``(points (N, 3) or None, names of the shapes used, warnings)``.
    """
    links = [f.name for f in model.frames if f.type == pin.FrameType.BODY and f.parentJoint == ankle_id]
    warnings: list[str] = []
    for kind in ("collisions", "visuals"):
        shapes = [(name, s) for name in links for s in getattr(urdf_links[name], kind)]
        clouds, used = [], []
        for name, shape in shapes:
            origin = shape.origin if shape.origin is not None else np.eye(4)
            pose = data.oMf[model.getFrameId(name, pin.FrameType.BODY)].homogeneous @ origin
            try:
                points, what = geometry_points(shape.geometry, pose, resolver)
            except ValueError as exc:
                warnings.append(f"{name} {kind[:-1]}: {exc}")
                continue
            clouds.append(points)
            used.append(f"{kind[:-1]} {what} of {name}")
        if clouds:
            if kind == "visuals":
                warnings.append(f"no usable collision shape on {', '.join(links)}: the visual ones were used")
            return np.vstack(clouds), used, warnings
    return None, [], warnings


def find_sole(leg, urdf_links: dict, model: pin.Model, data: pin.Data, resolver: MeshResolver) -> FoundSole:
    """The sole frame and rectangle of one leg (a :class:`~gaitfix.init_robot.legs.FoundLeg`).

    ``data`` holds the frames of the fixed-base ``model`` at q = 0.
    """
    points, used, warnings = foot_points(urdf_links, model, data, leg.ankle_id, resolver)
    links = [f.name for f in model.frames if f.type == pin.FrameType.BODY and f.parentJoint == leg.ankle_id]
    named = [name for name in links if "sole" in name.lower()]
    ankle = leg.foot_position
    if named:
        link = named[0]
        placement = data.oMf[model.getFrameId(link, pin.FrameType.BODY)]
        origin = placement.translation
        link_to_sole = pin.SE3(placement.rotation.T, np.zeros(3))
        frame_note = f"the URDF's sole link (named *sole*), {ankle[2] - origin[2]:.4g} m below the ankle"
    else:
        link = leg.foot_link
        if points is None:
            origin = ankle.copy()
            warnings.append("no readable foot geometry: the sole frame is at the ankle; set sole_offset")
        else:
            origin = np.array([ankle[0], ankle[1], points[:, 2].min()])
        link_to_sole = data.oMf[model.getFrameId(link, pin.FrameType.BODY)].actInv(pin.SE3(np.eye(3), origin))
        frame_note = (f"no link named *sole*: the foot link, sole frame under the ankle at the foot's lowest point, "
                      f"{ankle[2] - origin[2]:.4g} m below the ankle")
    if points is None:
        rect = (-0.1, 0.1, -0.05, 0.05)
        warnings.append("no readable foot geometry: sole_rect is a 0.2 x 0.1 m placeholder; measure the real sole")
        rect_note = "a placeholder"
    else:
        local = points - origin  # the sole frame is level, axes those of the root frame
        bottom = local[:, 2].min()
        footprint = local[local[:, 2] <= bottom + FOOTPRINT_HEIGHT, :2]
        rect = _at_least(inscribed_rectangle(footprint), MIN_SOLE_SIZE)
        if rect != inscribed_rectangle(footprint):
            warnings.append(f"the footprint is a line or a point: sole_rect is widened to {MIN_SOLE_SIZE * 1e3:g} mm")
        rect_note = (f"{rect[1] - rect[0]:.3f} x {rect[3] - rect[2]:.3f} m, the largest rectangle inside the "
                     f"footprint (points within {FOOTPRINT_HEIGHT * 1e3:g} mm of the lowest) of the {', '.join(used)}")
        if named:
            where = "below" if bottom <= 0 else "above"
            frame_note += f"; the foot's lowest point is {abs(bottom) * 1e3:.1f} mm {where} it"
            if abs(bottom) > MAX_SOLE_GAP:
                warnings.append(f"the sole link is {abs(bottom) * 1e3:.1f} mm off the foot's lowest point: "
                                "set sole_offset")
        if not (rect[0] < 0 < rect[1] and rect[2] < 0 < rect[3]):
            warnings.append("the rectangle does not contain the sole frame origin: check the foot geometry")
    return FoundSole(
        sole_link=link,
        sole_offset=tuple(float(v) for v in link_to_sole.translation),
        sole_rpy=tuple(float(v) for v in pin.rpy.matrixToRpy(link_to_sole.rotation)),
        sole_rect=rect,
        position=np.array(origin, float),
        frame_note=frame_note,
        rect_note=rect_note,
        warnings=tuple(warnings),
    )
