"""Draw one frame of a gaitfix MCAP with matplotlib, from the file's own messages and URDF attachment only.

Usage: ``python docs/foxglove/render_frame.py FILE.mcap --time T [-o frame.png]``.

What Foxglove's 3D panel would show at pattern time T [s]: the latest ``/tf`` message at or before T
gives every frame's transform in its parent (composed here from ``world`` down), the URDF attachment
gives each link's primitive visuals (box, sphere, cylinder at their ``<origin>`` in the link frame),
``/gait/scene``'s updates up to T give the entities (spheres locked to their frames, the friction
disc, the support polygon). Nothing else is read: not the pattern's columns, not the robot config,
not gaitfix. Left: the 3D view; right: from above, around the feet.
"""

from __future__ import annotations

import argparse
import xml.etree.ElementTree as ET

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms  # noqa: E402
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate  # noqa: E402
from mcap.reader import make_reader  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402


def quaternion_matrix(x, y, z, w) -> np.ndarray:
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def rpy_matrix(roll, pitch, yaw) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def read_frame(path: str, t: float):
    """The frame at ``t`` [s]: world poses {frame: (R, p)}, scene entities {id: entity}, URDF text."""
    ns = round(t * 1e9)
    transforms, entities, urdf = None, {}, None
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        for attachment in reader.iter_attachments():
            if attachment.name.endswith(".urdf"):
                urdf = attachment.data.decode()
        stream.seek(0)
        for _, channel, message in make_reader(stream).iter_messages(topics=["/tf", "/gait/scene"],
                                                                     ending_at=ns):
            if channel.topic == "/tf":
                transforms = FrameTransforms.FromString(message.data)
            else:
                update = SceneUpdate.FromString(message.data)
                for deletion in update.deletions:
                    entities.pop(deletion.id, None)
                for entity in update.entities:
                    entities[entity.id] = entity
    poses = {"world": (np.eye(3), np.zeros(3))}
    for transform in transforms.transforms:  # parents before children
        rotation, origin = poses[transform.parent_frame_id]
        r, p = transform.rotation, transform.translation
        poses[transform.child_frame_id] = (rotation @ quaternion_matrix(r.x, r.y, r.z, r.w),
                                           origin + rotation @ np.array([p.x, p.y, p.z]))
    return poses, entities, urdf


def box_faces(size, rotation, origin):
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * np.asarray(size) / 2
    world = corners @ rotation.T + origin
    faces = [(0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5)]
    return [world[list(face)] for face in faces]


def cylinder_faces(radius, length, rotation, origin, sides=12):
    angles = np.linspace(0, 2 * np.pi, sides + 1)
    ring = np.stack([radius * np.cos(angles), radius * np.sin(angles)], axis=1)
    bottom = np.column_stack([ring, np.full(len(ring), -length / 2)]) @ rotation.T + origin
    top = np.column_stack([ring, np.full(len(ring), length / 2)]) @ rotation.T + origin
    return [np.array([bottom[i], bottom[i + 1], top[i + 1], top[i]]) for i in range(sides)] + [bottom, top]


def sphere_faces(radius, origin, sides=10):
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, sides + 1), np.linspace(0, np.pi, sides // 2 + 1))
    points = np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)], axis=-1) * radius + origin
    return [np.array([points[i, j], points[i, j + 1], points[i + 1, j + 1], points[i + 1, j]])
            for i in range(points.shape[0] - 1) for j in range(points.shape[1] - 1)]


def link_faces(urdf: str, poses) -> list:
    """Every link visual's faces in the world, with the URDF's material colour."""
    root = ET.fromstring(urdf)
    colours = {m.get("name"): tuple(float(c) for c in m.find("color").get("rgba").split())
               for m in root.iter("material") if m.find("color") is not None}
    out = []
    for link in root.iter("link"):
        if link.get("name") not in poses:
            continue
        rotation, origin = poses[link.get("name")]
        for visual in link.iter("visual"):
            place = visual.find("origin")
            xyz = np.array([float(v) for v in (place.get("xyz", "0 0 0") if place is not None else "0 0 0").split()])
            rpy = [float(v) for v in (place.get("rpy", "0 0 0") if place is not None else "0 0 0").split()]
            r, p = rotation @ rpy_matrix(*rpy), origin + rotation @ xyz
            material = visual.find("material")
            colour = colours.get(material.get("name") if material is not None else None, (0.7, 0.7, 0.7, 1.0))
            geometry = visual.find("geometry")[0]
            if geometry.tag == "box":
                faces = box_faces([float(v) for v in geometry.get("size").split()], r, p)
            elif geometry.tag == "cylinder":
                faces = cylinder_faces(float(geometry.get("radius")), float(geometry.get("length")), r, p)
            elif geometry.tag == "sphere":
                faces = sphere_faces(float(geometry.get("radius")), p)
            else:
                continue  # meshes: not drawn here
            out.append((faces, colour))
    return out


def scene_items(entities, poses):
    """Spheres (centre, diameter, colour) and lines (points (M, 3), colour, closed) of the scene entities."""
    spheres, lines = [], []
    for entity in entities.values():
        rotation, origin = poses.get(entity.frame_id, (np.eye(3), np.zeros(3)))
        for sphere in entity.spheres:
            p = sphere.pose.position
            c = sphere.color
            spheres.append((origin + rotation @ np.array([p.x, p.y, p.z]), sphere.size.x, (c.r, c.g, c.b, c.a), entity.id))
        for line in entity.lines:
            points = np.array([[q.x, q.y, q.z] for q in line.points]) @ rotation.T + origin
            c = line.color
            lines.append((points, (c.r, c.g, c.b, c.a), line.type == 1, entity.id))
    return spheres, lines


def render(path: str, t: float, output: str) -> None:
    poses, entities, urdf = read_frame(path, t)
    faces = link_faces(urdf, poses)
    spheres, lines = scene_items(entities, poses)
    figure = plt.figure(figsize=(12, 6))
    view = figure.add_subplot(1, 2, 1, projection="3d")
    for polygons, colour in faces:
        view.add_collection3d(Poly3DCollection(polygons, facecolor=colour, edgecolor=(0, 0, 0, 0.15), linewidth=0.3))
    for centre, size, colour, name in spheres:
        view.scatter(*centre, s=(size * 900) ** 1.3, color=colour, depthshade=False, label=name)
    for points, colour, closed, name in lines:
        drawn = np.vstack([points, points[:1]]) if closed else points
        view.plot(*drawn.T, color=colour, linewidth=2, label=name)
    pelvis = np.mean([p for _, p in poses.values()], axis=0)
    for axis, centre in zip("xyz", pelvis):
        getattr(view, f"set_{axis}lim")(centre - 0.7, centre + 0.7)
    view.set_zlim(0, 1.4)
    view.set_box_aspect((1, 1, 1))
    view.view_init(elev=18, azim=-60)
    view.set_xlabel("x [m]"), view.set_ylabel("y [m]"), view.set_zlabel("z [m]")
    view.set_title(f"t = {t:.3f} s: links from /tf, visuals from the URDF attachment")
    top = figure.add_subplot(1, 2, 2)
    for points, colour, closed, name in lines:
        drawn = np.vstack([points, points[:1]]) if closed else points
        top.plot(drawn[:, 0], drawn[:, 1], color=colour, linewidth=2, label=name)
    for polygons, colour in faces:
        for face in polygons:
            top.fill(face[:, 0], face[:, 1], color=colour, alpha=0.08, linewidth=0)
    for centre, size, colour, name in spheres:
        top.scatter(centre[0], centre[1], s=(size * 900) ** 1.2, color=colour, label=name, zorder=3)
    top.set_aspect("equal")
    feet = np.array([p for name, (_, p) in poses.items() if "foot" in name])
    middle = feet.mean(axis=0) if len(feet) else pelvis
    top.set_xlim(middle[0] - 0.45, middle[0] + 0.45), top.set_ylim(middle[1] - 0.35, middle[1] + 0.35)
    top.set_xlabel("x [m]"), top.set_ylabel("y [m]")
    top.set_title("from above: support polygon, ZMPs, CoM, friction disc")
    handles, labels = top.get_legend_handles_labels()
    unique = dict(zip(labels, handles))
    top.legend(unique.values(), unique.keys(), loc="upper left", fontsize=8)
    figure.tight_layout()
    figure.savefig(output, dpi=110)
    plt.close(figure)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mcap")
    parser.add_argument("--time", type=float, required=True, help="Pattern time [s].")
    parser.add_argument("-o", "--output", default="frame.png")
    args = parser.parse_args()
    render(args.mcap, args.time, args.output)


if __name__ == "__main__":
    main()
