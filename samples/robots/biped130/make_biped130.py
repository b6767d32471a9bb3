#!/usr/bin/env python3
"""Generate ``biped130.urdf``: a 1.30 m / ~50 kg sample biped made of primitives.

Run from the repository root (writes ``biped130.urdf`` next to this script):

    python samples/robots/biped130/make_biped130.py

Conventions
-----------
* x forward, y left, z up.  All joint origins have rpy = 0, so at zero joint
  angles the legs hang straight down and the feet are flat.
* ``pelvis`` is the root link.  There is no floating joint in the URDF: the
  tool adds a free-flyer itself.
* Every link is ONE primitive (box, cylinder or sphere), used identically as
  <visual> and <collision>.  The primitive is centred on the link's CoM and
  its inertia tensor is computed from the shape and the mass (uniform density).
* Leg sign conventions (axis +y for all pitch joints): a negative hip pitch
  swings the thigh forward, a positive knee angle bends the knee (the shin
  swings backward), a negative ankle pitch lifts the toes.  Crouching is thus
  hip ~ -0.4, knee ~ +0.8, ankle ~ -0.4.  The elbow (also axis +y) bends the
  natural way (hand forward) for NEGATIVE angles.

Only numpy and the standard library are needed.
"""
from pathlib import Path
import xml.etree.ElementTree as ET

import numpy as np

# --------------------------------------------------------------------------
# Dimensions [m]
# --------------------------------------------------------------------------
HIP_Y = 0.08          # lateral hip offset from the pelvis centre
HIP_YAW_Z = -0.06     # hip-yaw origin below the pelvis centre (= pelvis bottom)
HIP_ROLL_Z = -0.04    # hip roll/pitch intersection below the hip-yaw origin
THIGH = 0.28          # hip pitch -> knee
SHIN = 0.28           # knee -> ankle
ANKLE_H = 0.06        # ankle axes above the sole
SHOULDER = (0.0, 0.20, 0.32)   # left shoulder in the torso frame
UPPER_ARM = 0.25      # shoulder -> elbow
NECK = (0.0, 0.0, 0.37)        # head-yaw origin in the torso frame

# --------------------------------------------------------------------------
# Link table: mass [kg], shape, shape size, shape centre (= CoM) in link frame
#   box: (x, y, z) edge lengths   cylinder: (radius, length along z)
#   sphere: (radius,)
# Left-side links are written with "l_"; the right side mirrors y.
# --------------------------------------------------------------------------
LINKS = {
    "pelvis":         (10.0, "box",      (0.16, 0.26, 0.12),  (0.0, 0.0, 0.0)),
    "torso":          (21.0, "box",      (0.18, 0.30, 0.36),  (0.01, 0.0, 0.18)),
    "head":           (2.5,  "sphere",   (0.075,),            (0.0, 0.0, 0.075)),
    "l_shoulder":     (0.2,  "sphere",   (0.04,),             (0.0, 0.0, 0.0)),
    "l_upper_arm":    (0.9,  "cylinder", (0.035, 0.24),       (0.0, 0.0, -0.12)),
    "l_forearm":      (0.7,  "cylinder", (0.03, 0.22),        (0.0, 0.0, -0.11)),
    "l_hip_yaw_link": (0.4,  "cylinder", (0.04, 0.02),        (0.0, 0.0, -0.01)),
    "l_hip_roll_link": (0.5, "box",      (0.08, 0.05, 0.05),  (0.0, 0.0, 0.0)),
    # thigh/shin: CoM ~40 % of the segment length below the proximal joint,
    # slightly forward of the joint line.
    "l_thigh":        (2.8,  "cylinder", (0.055, 0.18),       (0.01, 0.0, -0.40 * THIGH)),
    "l_shin":         (1.7,  "cylinder", (0.045, 0.22),       (0.005, 0.0, -0.42 * SHIN)),
    "l_ankle_link":   (0.2,  "sphere",   (0.03,),             (0.0, 0.0, 0.0)),
    # sole footprint x in [-0.08, 0.14], y in [-0.06, 0.06]; 3 cm thick,
    # bottom face on the sole (ANKLE_H below the ankle).
    "l_foot":         (0.8,  "box",      (0.22, 0.12, 0.03),  (0.03, 0.0, -ANKLE_H + 0.015)),
}

# --------------------------------------------------------------------------
# Joint table: name, parent, child, origin xyz, axis, (lower, upper) [rad],
# effort [N m].  axis None = fixed joint.  Written for the left side; for the
# right side y is mirrored and the limits of roll/yaw joints are mirrored.
# --------------------------------------------------------------------------
VELOCITY = 20.0  # rad/s, all revolute joints: the velocity limit of the actuator class the efforts stand for
# (README, "Actuators": Unitree G1's high-torque leg motor, 139 N·m at 20 rad/s), not fitted to any pattern
JOINTS = [
    ("torso_fixed",     "pelvis", "torso", (0.0, 0.0, 0.06), None, None, None),
    ("head_yaw",        "torso", "head", NECK, "z", (-1.2, 1.2), 10.0),
    ("l_shoulder_pitch", "torso", "l_shoulder", SHOULDER, "y", (-3.0, 1.2), 40.0),
    ("l_shoulder_roll", "l_shoulder", "l_upper_arm", (0, 0, 0), "x", (-0.05, 2.5), 40.0),
    ("l_elbow",         "l_upper_arm", "l_forearm", (0, 0, -UPPER_ARM), "y", (-2.5, 0.0), 25.0),
    ("l_hip_yaw",       "pelvis", "l_hip_yaw_link", (0.0, HIP_Y, HIP_YAW_Z), "z", (-0.6, 0.6), 80.0),
    ("l_hip_roll",      "l_hip_yaw_link", "l_hip_roll_link", (0, 0, HIP_ROLL_Z), "x", (-0.5, 0.5), 120.0),
    ("l_hip_pitch",     "l_hip_roll_link", "l_thigh", (0, 0, 0), "y", (-2.0, 0.6), 150.0),
    ("l_knee",          "l_thigh", "l_shin", (0, 0, -THIGH), "y", (0.0, 2.4), 150.0),
    ("l_ankle_pitch",   "l_shin", "l_ankle_link", (0, 0, -SHIN), "y", (-1.0, 0.8), 80.0),
    ("l_ankle_roll",    "l_ankle_link", "l_foot", (0, 0, 0), "x", (-0.5, 0.5), 60.0),
]

AXES = {"x": (1, 0, 0), "y": (0, 1, 0), "z": (0, 0, 1)}
COLORS = {"body": "0.7 0.7 0.75 1", "limb": "0.3 0.45 0.7 1", "foot": "0.2 0.2 0.2 1"}


# --------------------------------------------------------------------------
# Inertia of uniform primitives about their centre (URDF cylinder axis = z)
# --------------------------------------------------------------------------
def box_inertia(m, a, b, c):
    """Solid box with edges a (x), b (y), c (z):
    Ixx = m/12 (b² + c²),  Iyy = m/12 (a² + c²),  Izz = m/12 (a² + b²)."""
    return np.diag([b**2 + c**2, a**2 + c**2, a**2 + b**2]) * m / 12.0


def cylinder_inertia(m, r, h):
    """Solid cylinder, radius r, length h along z:
    Ixx = Iyy = m/12 (3 r² + h²),  Izz = m r² / 2."""
    i_xy = m / 12.0 * (3 * r**2 + h**2)
    return np.diag([i_xy, i_xy, m * r**2 / 2.0])


def sphere_inertia(m, r):
    """Solid sphere of radius r:  Ixx = Iyy = Izz = 2/5 m r²."""
    return np.eye(3) * 0.4 * m * r**2


def inertia(mass, shape, size):
    return {"box": box_inertia, "cylinder": cylinder_inertia,
            "sphere": sphere_inertia}[shape](mass, *size)


# --------------------------------------------------------------------------
# Mirroring of the left-side tables
# --------------------------------------------------------------------------
def mirror_name(name):
    return "r_" + name[2:] if name.startswith("l_") else name


def mirror_xyz(xyz):
    return (xyz[0], -xyz[1], xyz[2])


def all_links():
    links = dict(LINKS)
    for name, (m, shape, size, xyz) in LINKS.items():
        if name.startswith("l_"):
            links[mirror_name(name)] = (m, shape, size, mirror_xyz(xyz))
    return links


def all_joints():
    joints = list(JOINTS)
    for name, parent, child, xyz, axis, limits, effort in JOINTS:
        if name.startswith("l_"):
            lo, hi = limits
            if axis in ("x", "z"):          # roll / yaw: mirror the range
                lo, hi = -hi, -lo
            joints.append((mirror_name(name), mirror_name(parent), mirror_name(child),
                           mirror_xyz(xyz), axis, (lo, hi), effort))
    return joints


# --------------------------------------------------------------------------
# URDF writing
# --------------------------------------------------------------------------
def fmt(values):
    return " ".join(f"{float(v):.6g}" for v in values)


def color_of(link):
    if link.endswith("foot"):
        return "foot"
    return "body" if link in ("pelvis", "torso", "head") else "limb"


def shape_element(parent, shape, size):
    geometry = ET.SubElement(parent, "geometry")
    if shape == "box":
        ET.SubElement(geometry, "box", size=fmt(size))
    elif shape == "cylinder":
        ET.SubElement(geometry, "cylinder", radius=fmt(size[:1]), length=fmt(size[1:]))
    else:
        ET.SubElement(geometry, "sphere", radius=fmt(size))


def add_link(robot, name, mass, shape, size, xyz):
    link = ET.SubElement(robot, "link", name=name)
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz=fmt(xyz), rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=fmt([mass]))
    I = inertia(mass, shape, size)
    ET.SubElement(inertial, "inertia", ixx=fmt([I[0, 0]]), ixy="0", ixz="0",
                  iyy=fmt([I[1, 1]]), iyz="0", izz=fmt([I[2, 2]]))
    for tag in ("visual", "collision"):
        element = ET.SubElement(link, tag)
        ET.SubElement(element, "origin", xyz=fmt(xyz), rpy="0 0 0")
        shape_element(element, shape, size)
        if tag == "visual":
            ET.SubElement(element, "material", name=color_of(name))


def add_joint(robot, name, parent, child, xyz, axis, limits, effort):
    joint = ET.SubElement(robot, "joint", name=name,
                          type="fixed" if axis is None else "revolute")
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=child)
    ET.SubElement(joint, "origin", xyz=fmt(xyz), rpy="0 0 0")
    if axis is not None:
        ET.SubElement(joint, "axis", xyz=fmt(AXES[axis]))
        ET.SubElement(joint, "limit", lower=fmt([limits[0]]), upper=fmt([limits[1]]),
                      effort=fmt([effort]), velocity=fmt([VELOCITY]))


def build_urdf():
    robot = ET.Element("robot", name="biped130")
    robot.append(ET.Comment(" Generated by make_biped130.py (do not edit by hand) "))
    for name, rgba in COLORS.items():
        material = ET.SubElement(robot, "material", name=name)
        ET.SubElement(material, "color", rgba=rgba)
    for name, (mass, shape, size, xyz) in all_links().items():
        add_link(robot, name, mass, shape, size, xyz)
    for joint in all_joints():
        add_joint(robot, *joint)
    ET.indent(robot)
    return ET.tostring(robot, encoding="unicode", xml_declaration=True) + "\n"


def main():
    out = Path(__file__).resolve().with_name("biped130.urdf")
    out.write_text(build_urdf())
    links = all_links()
    total = sum(m for m, *_ in links.values())
    legs = sum(links[n][0] for n in ("l_thigh", "l_shin", "r_thigh", "r_shin"))
    print(f"wrote {out}  ({len(links)} links, total mass {total:.2f} kg, "
          f"thigh+shin {100 * legs / total:.1f} %)")


if __name__ == "__main__":
    main()
