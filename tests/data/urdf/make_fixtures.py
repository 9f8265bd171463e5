#!/usr/bin/env python3
"""Writes the issue-19 fixtures of tests/data/urdf (public-like arms and broken inputs).

Run from anywhere: python3 tests/data/urdf/make_fixtures.py. The files are checked in; this
script says how they were made (and makes them again if a fixture has to change).
"""
import os
import struct

HERE = os.path.dirname(os.path.abspath(__file__))


def write(rel, text, mode="w"):
    path = os.path.join(HERE, rel)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, mode) as f:
        f.write(text)


def box_stl(sx, sy, sz):
    """A binary STL of a box centred at the origin."""
    hx, hy, hz = sx / 2, sy / 2, sz / 2
    v = [(x, y, z) for x in (-hx, hx) for y in (-hy, hy) for z in (-hz, hz)]
    faces = [(0, 2, 3), (0, 3, 1), (4, 5, 7), (4, 7, 6), (0, 1, 5), (0, 5, 4),
             (2, 6, 7), (2, 7, 3), (0, 4, 6), (0, 6, 2), (1, 3, 7), (1, 7, 5)]
    out = b"mimic fixture box".ljust(80, b" ") + struct.pack("<I", len(faces))
    for a, b, c in faces:
        out += struct.pack("<3f", 0, 0, 0)
        for k in (a, b, c):
            out += struct.pack("<3f", *v[k])
        out += b"\0\0"
    return out


def inertial(mass, sx, sy, sz, xyz="0 0 0"):
    ixx = mass * (sy * sy + sz * sz) / 12
    iyy = mass * (sx * sx + sz * sz) / 12
    izz = mass * (sx * sx + sy * sy) / 12
    return (f'<inertial><origin xyz="{xyz}"/><mass value="{mass}"/>'
            f'<inertia ixx="{ixx:.6g}" iyy="{iyy:.6g}" izz="{izz:.6g}" ixy="0" ixz="0" iyz="0"/></inertial>')


def box(sx, sy, sz, xyz="0 0 0"):
    return f'<origin xyz="{xyz}"/><geometry><box size="{sx} {sy} {sz}"/></geometry>'


# --- A ROS workspace: packages found by the <name> of their package.xml, not by folder name.
PKG = "ros_ws/src/universal_robot/ur_description_fixture"
write(f"{PKG}/package.xml", """<?xml version="1.0"?>
<!-- The folder is ur_description_fixture; the package is ur5_fixture_description. -->
<package format="2">
  <name>ur5_fixture_description</name>
  <version>0.0.1</version>
  <description>mimic test fixture: a UR5-like arm's meshes</description>
  <maintainer email="none@example.com">mimic</maintainer>
  <license>BSD</license>
</package>
""")
UR_LINKS = {  # name: (mass, box size, box centre)
    "base_link": (4.0, (0.15, 0.15, 0.089), "0 0 0.0445"),
    "shoulder_link": (3.7, (0.12, 0.15, 0.12), "0 0.06 0"),
    "upper_arm_link": (8.393, (0.425, 0.09, 0.09), "0.2125 0 0"),
    "forearm_link": (2.275, (0.392, 0.07, 0.07), "0.196 0 0"),
    "wrist_1_link": (1.219, (0.08, 0.08, 0.08), "0 0 -0.03"),
    "wrist_2_link": (1.219, (0.07, 0.07, 0.07), "0 0 -0.025"),
    "wrist_3_link": (0.1879, (0.08, 0.08, 0.03), "0 0 -0.015"),
}
for name, (_, size, _) in UR_LINKS.items():
    write(f"{PKG}/meshes/visual/{name}.stl", box_stl(*size), "wb")
# The zero pose of the real UR5 is the arm stretched out at shoulder height with the wrist
# hanging down: here its lowest point is 49 mm below the base, i.e. inside the table.
UR_JOINTS = [  # name, parent, child, origin, axis, lower, upper
    ("shoulder_pan_joint", "base_link", "shoulder_link", "0 0 0.089159", "0 0 1", -6.28, 6.28),
    ("shoulder_lift_joint", "shoulder_link", "upper_arm_link", "0 0.13585 0", "0 1 0", -6.28, 6.28),
    ("elbow_joint", "upper_arm_link", "forearm_link", "0.425 -0.1197 0", "0 1 0", -3.14, 3.14),
    ("wrist_1_joint", "forearm_link", "wrist_1_link", "0.39225 0 0", "0 1 0", -6.28, 6.28),
    ("wrist_2_joint", "wrist_1_link", "wrist_2_link", "0 0.093 -0.05", "0 0 1", -6.28, 6.28),
    ("wrist_3_joint", "wrist_2_link", "wrist_3_link", "0 0 -0.058159", "0 0 1", -6.28, 6.28),
]
parts = ['<?xml version="1.0"?>',
         "<!-- Fixture: a UR5-like 6-joint arm as ROS-Industrial writes it: every effort 0, meshes",
         "     behind package:// URIs of a package whose folder has another name, and the wrist",
         "     49 mm below the table top at the zero pose. Made by make_fixtures.py. -->",
         '<robot name="ur5_like">']
for name, (mass, size, centre) in UR_LINKS.items():
    parts.append(f'  <link name="{name}">{inertial(mass, *size, centre)}'
                 f'<visual><origin xyz="{centre}"/><geometry><mesh filename="package://ur5_fixture_description/meshes/visual/{name}.stl"/></geometry></visual>'
                 f'<collision>{box(*size, centre)}</collision></link>')
for name, parent, child, origin, axis, lo, hi in UR_JOINTS:
    parts.append(f'  <joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
                 f'<origin xyz="{origin}"/><axis xyz="{axis}"/>'
                 f'<limit lower="{lo}" upper="{hi}" effort="0" velocity="3.15"/></joint>')
parts.append("</robot>\n")
write("ur5_like.urdf", "\n".join(parts))

# --- A package named "drake" in a folder that is not: package://drake/... as Drake's models use.
write("ros_ws/share/drake_models/package.xml",
      "<package format=\"3\"><!-- <name>not_this</name> --><name>drake</name><version>1.0.0</version></package>\n")
write("ros_ws/share/drake_models/meshes/link.stl", box_stl(0.05, 0.05, 0.1), "wb")
write("drake_like.urdf", f"""<?xml version="1.0"?>
<!-- Fixture: meshes behind package://drake/ (a package found by its package.xml); the effort
     limit left out of <limit> altogether. -->
<robot name="drake_like">
  <link name="base">{inertial(1.0, 0.1, 0.1, 0.04, "0 0 0.02")}<collision>{box(0.1, 0.1, 0.04, "0 0 0.02")}</collision></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.04"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" velocity="1"/></joint>
  <link name="l1">{inertial(0.5, 0.05, 0.05, 0.1, "0 0 0.05")}
    <visual><origin xyz="0 0 0.05"/><geometry><mesh filename="package://drake/meshes/link.stl"/></geometry></visual>
    <collision><origin xyz="0 0 0.05"/><geometry><mesh filename="package://drake/meshes/link.stl"/></geometry></collision></link>
</robot>
""")

# --- A heavy KUKA-like arm: efforts 0, links of 10-150 kg, stretched out at the zero pose.
KUKA = [  # joint, child, origin, axis, lower, upper, mass, size, centre
    ("a1", "link_1", "0 0 0.2", "0 0 1", -3.22, 3.22, 150.0, (0.4, 0.4, 0.4), "0 0 0.2"),
    ("a2", "link_2", "0.26 0 0.475", "0 1 0", -0.5, 1.48, 80.0, (0.68, 0.15, 0.15), "0.34 0 0"),
    ("a3", "link_3", "0.68 0 0", "0 1 0", -2.1, 2.1, 40.0, (0.67, 0.12, 0.12), "0.335 0 0"),
    ("a4", "link_4", "0.67 0 0", "1 0 0", -6.1, 6.1, 15.0, (0.1, 0.1, 0.1), "0.05 0 0"),
    ("a5", "link_5", "0.1 0 0", "0 1 0", -2.1, 2.1, 10.0, (0.1, 0.1, 0.1), "0.05 0 0"),
    ("a6", "link_6", "0.1 0 0", "1 0 0", -6.1, 6.1, 3.0, (0.04, 0.1, 0.1), "0.02 0 0"),
]
parts = ['<?xml version="1.0"?>',
         "<!-- Fixture: a heavy KUKA-KR16-like arm: every effort 0 (as in ROS-Industrial), 300 kg",
         "     in all, stretched out horizontally at the zero pose. Made by make_fixtures.py. -->",
         '<robot name="heavy_arm">',
         f'  <link name="base_link">{inertial(100.0, 0.5, 0.5, 0.2, "0 0 0.1")}<collision>{box(0.5, 0.5, 0.2, "0 0 0.1")}</collision></link>']
parent = "base_link"
for joint, child, origin, axis, lo, hi, mass, size, centre in KUKA:
    parts.append(f'  <joint name="{joint}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
                 f'<origin xyz="{origin}"/><axis xyz="{axis}"/><limit lower="{lo}" upper="{hi}" effort="0" velocity="2.5"/></joint>')
    parts.append(f'  <link name="{child}">{inertial(mass, *size, centre)}<visual>{box(*size, centre)}</visual>'
                 f'<collision>{box(*size, centre)}</collision></link>')
    parent = child
parts.append("</robot>\n")
write("heavy_arm.urdf", "\n".join(parts))

# --- A gripper with <mimic> fingers.
write("gripper_mimic.urdf", f"""<?xml version="1.0"?>
<!-- Fixture: a wrist and a parallel gripper whose right finger and thumb follow the left finger
     through <mimic> (multiplier and offset), as grippers' coupled fingers do. -->
<robot name="gripper_mimic">
  <link name="base">{inertial(0.5, 0.08, 0.08, 0.1, "0 0 0.05")}<collision>{box(0.08, 0.08, 0.1, "0 0 0.05")}</collision></link>
  <joint name="wrist" type="revolute"><parent link="base"/><child link="palm"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="5" velocity="1"/></joint>
  <link name="palm">{inertial(0.3, 0.1, 0.1, 0.02, "0 0 0.01")}<collision>{box(0.1, 0.1, 0.02, "0 0 0.01")}</collision></link>
  <joint name="finger_left" type="prismatic"><parent link="palm"/><child link="left"/><origin xyz="0 0.005 0.02"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.1"/></joint>
  <link name="left">{inertial(0.05, 0.02, 0.01, 0.05, "0 0 0.025")}<collision>{box(0.02, 0.01, 0.05, "0 0 0.025")}</collision></link>
  <joint name="finger_right" type="prismatic"><parent link="palm"/><child link="right"/><origin xyz="0 -0.005 0.02"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.1"/><mimic joint="finger_left"/></joint>
  <link name="right">{inertial(0.05, 0.02, 0.01, 0.05, "0 0 0.025")}<collision>{box(0.02, 0.01, 0.05, "0 0 0.025")}</collision></link>
  <joint name="thumb" type="revolute"><parent link="palm"/><child link="thumb_link"/><origin xyz="0.04 0 0.02"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="2" velocity="1"/><mimic joint="finger_left" multiplier="10" offset="0.1"/></joint>
  <link name="thumb_link">{inertial(0.02, 0.01, 0.01, 0.03, "0 0 0.015")}<collision>{box(0.01, 0.01, 0.03, "0 0 0.015")}</collision></link>
</robot>
""")
write("mimic_unknown.urdf", f"""<?xml version="1.0"?>
<!-- Fixture: a <mimic> that names a joint the URDF does not have. -->
<robot name="mimic_unknown">
  <link name="base"/>
  <joint name="j" type="revolute"><parent link="base"/><child link="l"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/><mimic joint="ghost_joint"/></joint>
  <link name="l">{inertial(0.1, 0.02, 0.02, 0.02)}</link>
</robot>
""")

# --- A joint that runs away: 10 kN m on a 0.1 kg link, no limit.
write("runaway.urdf", f"""<?xml version="1.0"?>
<!-- Fixture: a continuous joint with a huge effort limit on a tiny link: any effort command
     spins it up to Bullet's velocity cap within a step (a diverging simulation). -->
<robot name="runaway">
  <link name="base">{inertial(1.0, 0.1, 0.1, 0.04, "0 0 0.02")}<collision>{box(0.1, 0.1, 0.04, "0 0 0.02")}</collision></link>
  <joint name="spin" type="continuous"><parent link="base"/><child link="rotor"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit effort="10000" velocity="1"/></joint>
  <link name="rotor"><inertial><mass value="0.1"/><inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><box size="0.1 0.01 0.01"/></geometry></collision></link>
</robot>
""")

# --- A lever for the effort command: 1 kg at 0.2 m on a horizontal axis.
write("lever.urdf", f"""<?xml version="1.0"?>
<!-- Fixture: a lever, 1 kg at 0.2 m from a horizontal axis (the y axis), horizontal at 0; gravity
     torque at 0: 1.962 N m (a positive angle lowers it); effort limit 5 N m; limits [-1, 1]. -->
<robot name="lever">
  <link name="base"/>
  <joint name="pivot" type="revolute"><parent link="base"/><child link="arm"/><origin xyz="0 0 0.5"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="5" velocity="2"/></joint>
  <link name="arm"><inertial><origin xyz="0.2 0 0"/><mass value="1"/><inertia ixx="0.0001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0.2 0 0"/><geometry><box size="0.05 0.02 0.02"/></geometry></collision></link>
</robot>
""")

# --- Joints that start at a limit, for the exercise stage.
write("limits_bot.urdf", f"""<?xml version="1.0"?>
<!-- Fixture: two joints; 'down_only' has limits [-1, 0], so it starts at its upper limit. -->
<robot name="limits_bot">
  <link name="base">{inertial(1.0, 0.1, 0.1, 0.04, "0 0 0.02")}<collision>{box(0.1, 0.1, 0.04, "0 0 0.02")}</collision></link>
  <joint name="yaw" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.04"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="5" velocity="1"/></joint>
  <link name="l1">{inertial(0.3, 0.04, 0.04, 0.1, "0 0 0.05")}<collision>{box(0.04, 0.04, 0.1, "0 0 0.05")}</collision></link>
  <joint name="down_only" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="0" effort="5" velocity="1"/></joint>
  <link name="l2">{inertial(0.2, 0.1, 0.02, 0.02, "0.05 0 0")}<collision>{box(0.1, 0.02, 0.02, "0.05 0 0")}</collision></link>
</robot>
""")

# --- Inertials that are not numbers, not finite or beyond physical sense.
def one_link(name, inertial_xml, comment):
    write(f"{name}.urdf", f"""<?xml version="1.0"?>
<!-- Fixture: {comment} -->
<robot name="{name}">
  <link name="base"/>
  <joint name="j" type="revolute"><parent link="base"/><child link="bad_link"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="bad_link">{inertial_xml}<collision><geometry><box size="0.02 0.02 0.02"/></geometry></collision></link>
</robot>
""")

I6 = 'ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"'
one_link("mass_nan", f'<inertial><mass value="nan"/><inertia {I6}/></inertial>', "a mass of nan")
one_link("mass_abc", f'<inertial><mass value="abc"/><inertia {I6}/></inertial>', "a mass that is not a number")
one_link("mass_huge", f'<inertial><mass value="1e300"/><inertia {I6}/></inertial>', "a mass of 1e300 kg")
one_link("mass_grams", f'<inertial><mass value="56143"/><inertia {I6}/></inertial>',
         "a finger of 56,143 kg (a SolidWorks export's grams as kilograms): accepted, with a warning")
one_link("inertia_negative", '<inertial><mass value="1"/><inertia ixx="-0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>',
         "a negative moment of inertia")
one_link("inertia_zero", '<inertial><mass value="0.5"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial>',
         "an all-zero inertia (accepted with the documented floor and a warning)")

# --- Meshes that cannot be read.
write("meshes/zeros.stl", b"\0" * 684, "wb")
write("meshes/empty.stl", b"", "wb")
write("meshes/not_a_mesh.stl", "this is a text file, not a mesh\n")


def mesh_link(name, visual, collision, comment):
    v = f'<visual><geometry><mesh filename="{visual}"/></geometry></visual>' if visual else ""
    c = (f'<collision><geometry><mesh filename="{collision}"/></geometry></collision>' if collision
         else '<collision><geometry><box size="0.03 0.03 0.03"/></geometry></collision>')
    write(f"{name}.urdf", f"""<?xml version="1.0"?>
<!-- Fixture: {comment} -->
<robot name="{name}">
  <link name="base">{inertial(1.0, 0.1, 0.1, 0.04, "0 0 0.02")}</link>
  <joint name="j" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="l1">{inertial(0.2, 0.03, 0.03, 0.03)}{v}{c}</link>
</robot>
""")


mesh_link("zero_visual", "meshes/zeros.stl", None,
          "a visual mesh that is a file of zeros: a warning, the link drawn with its collision box")
mesh_link("zero_collision", None, "meshes/zeros.stl", "a collision mesh that is a file of zeros: an error")
mesh_link("empty_collision", None, "meshes/empty.stl", "a collision mesh of 0 bytes: an error")
mesh_link("text_collision", None, "meshes/not_a_mesh.stl", "a collision mesh that is a text file: an error")

# --- Four missing files of four kinds, reported in one error.
write("many_missing.urdf", f"""<?xml version="1.0"?>
<!-- Fixture: four missing mesh files: a relative path, a package nobody has, a file missing from
     a package that exists (ur5_fixture_description in ros_ws), and an absolute file:// URI. -->
<robot name="many_missing">
  <link name="base">{inertial(1.0, 0.1, 0.1, 0.04, "0 0 0.02")}
    <visual><geometry><mesh filename="meshes/gone.stl"/></geometry></visual>
    <collision><geometry><mesh filename="package://nowhere_description/meshes/base.stl"/></geometry></collision></link>
  <joint name="j" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="l1">{inertial(0.2, 0.03, 0.03, 0.03)}
    <visual><geometry><mesh filename="package://ur5_fixture_description/meshes/visual/nope.stl"/></geometry></visual>
    <collision><geometry><mesh filename="file:///nonexistent/mimic/abs.stl"/></geometry></collision></link>
</robot>
""")


# --- A joint origin that is not a number (urdfdom refuses it; the message names the joint).
write("origin_nan.urdf", f"""<?xml version="1.0"?>
<!-- Fixture: a joint origin of nan. -->
<robot name="origin_nan">
  <link name="base"/>
  <joint name="bad_joint" type="revolute"><parent link="base"/><child link="l"/><origin xyz="nan 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="l">{inertial(0.1, 0.02, 0.02, 0.02)}</link>
</robot>
""")

# A base and one link `l` on one joint (by default a revolute `j` of +-1 rad): most of the
# session-15 fixtures, each differing in the link, the joint or the <robot> element.
J_REVOLUTE = ('<joint name="j" type="revolute"><parent link="base"/><child link="l"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>\n'
              '    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>')


def one_joint(name, comment, link_body, joint=J_REVOLUTE, robot_attrs=""):
    write(f"{name}.urdf", f"""<?xml version="1.0"?>
<!-- Fixture: {comment} -->
<robot name="{name}"{robot_attrs}>
  <link name="base"/>
  {joint}
  <link name="l">{link_body}</link>
</robot>
""")


# --- Session 15 (other people's URDFs, a reviewer's findings).
# A plunger of a 3 cm cube, once as a <box> and once as a mesh of the same cube: both must stop on
# the table at the same height (a mesh's collision margin once held it 4 cm above).
write("meshes/cube30.stl", box_stl(0.03, 0.03, 0.03), "wb")
for kind, geometry in (("box", '<box size="0.03 0.03 0.03"/>'), ("mesh", '<mesh filename="meshes/cube30.stl"/>')):
    write(f"plunger_{kind}.urdf", f"""<?xml version="1.0"?>
<!-- Fixture: a 3 cm cube on a prismatic joint, lowered onto the table ({kind} collision). -->
<robot name="plunger_{kind}">
  <link name="base"/>
  <joint name="lift" type="prismatic">
    <parent link="base"/><child link="cube"/><origin xyz="0.1 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-0.2" upper="0.05" effort="20" velocity="0.2"/>
  </joint>
  <link name="cube">{inertial(0.2, 0.03, 0.03, 0.03)}
    <visual><geometry>{geometry}</geometry></visual>
    <collision><geometry>{geometry}</geometry></collision>
  </link>
</robot>
""")

# A xacro file, and a URDF with a xacro expression left in it.
write("arm.xacro", """<?xml version="1.0"?>
<!-- Fixture: a xacro file, not expanded. -->
<robot name="arm" xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:property name="len" value="0.3"/>
  <link name="base"/>
</robot>
""")
one_joint("xacro_leftover", "expanded by hand, with one ${...} left in a visual origin.",
          f"""{inertial(0.1, 0.02, 0.02, 0.02)}
    <visual><origin xyz="0 0 0" rpy="0 0 ${{pi/2}}"/><geometry><box size="0.02 0.02 0.02"/></geometry></visual>
    <collision><geometry><box size="0.02 0.02 0.02"/></geometry></collision>""",
          robot_attrs=' xmlns:xacro="http://www.ros.org/wiki/xacro"')
# A collision urdfdom cannot parse (scale with commas): it would drop the link's collider.
one_joint("bad_scale", "a mesh scale written with commas.", f"""{inertial(0.1, 0.02, 0.02, 0.02)}
    <visual><geometry><box size="0.02 0.02 0.02"/></geometry></visual>
    <collision><geometry><mesh filename="meshes/cube30.stl" scale="1,1,1"/></geometry></collision>""")
# <limit> without lower and upper (an error), and without upper (a warning: 0, as the format says).
for name, bounds in (("limit_no_bounds", ""), ("limit_no_upper", ' lower="-1"')):
    one_joint(name, f"a revolute joint whose <limit> leaves out {'both bounds' if not bounds else 'upper'}.",
              inertial(0.1, 0.02, 0.02, 0.02),
              joint='<joint name="swing" type="revolute"><parent link="base"/><child link="l"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/>\n'
                    f'    <limit{bounds} effort="1" velocity="1"/></joint>')
# A hand with two fingers (the deepest links, tied): its end effector is the hand; and the same
# with a tool frame named as ROS arms name it.
def hand_urdf(name, extra):
    return f"""<?xml version="1.0"?>
<!-- Fixture: an arm whose hand carries two fingers{extra and ", and a tcp frame" or ""}. -->
<robot name="{name}">
  <link name="base"/>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="arm"/><origin xyz="0 0 0.05"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
  <link name="arm">{inertial(0.5, 0.04, 0.04, 0.3, "0 0 0.15")}<collision>{box(0.04, 0.04, 0.3, "0 0 0.15")}</collision></link>
  <joint name="wrist" type="fixed"><parent link="arm"/><child link="hand"/><origin xyz="0 0 0.3"/></joint>
  <link name="hand">{inertial(0.2, 0.06, 0.02, 0.02)}<collision>{box(0.06, 0.02, 0.02)}</collision></link>
  <joint name="finger_a" type="prismatic"><parent link="hand"/><child link="finger_left"/><origin xyz="0.02 0 0.03"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.02" effort="5" velocity="0.1"/></joint>
  <link name="finger_left">{inertial(0.02, 0.01, 0.01, 0.03)}<collision>{box(0.01, 0.01, 0.03)}</collision></link>
  <joint name="finger_b" type="prismatic"><parent link="hand"/><child link="finger_right"/><origin xyz="-0.02 0 0.03"/><axis xyz="-1 0 0"/>
    <limit lower="0" upper="0.02" effort="5" velocity="0.1"/></joint>
  <link name="finger_right">{inertial(0.02, 0.01, 0.01, 0.03)}<collision>{box(0.01, 0.01, 0.03)}</collision></link>
{extra}</robot>
"""
write("two_fingers.urdf", hand_urdf("two_fingers", ""))
write("two_fingers_tcp.urdf", hand_urdf("two_fingers_tcp", """  <joint name="tcp_joint" type="fixed"><parent link="hand"/><child link="hand_tcp"/><origin xyz="0 0 0.04"/></joint>
  <link name="hand_tcp"/>
"""))
# A tool frame under a namespace (as UR's ROS 2 description names it), and a <gazebo> block with
# what xacro would have filled in (urdfdom reads no <gazebo>: the file is a URDF all the same).
write("two_fingers_ns.urdf", hand_urdf("two_fingers_ns", """  <joint name="tool0_joint" type="fixed"><parent link="hand"/><child link="ur5e/tool0"/><origin xyz="0 0 0.04"/></joint>
  <link name="ur5e/tool0"/>
  <gazebo><plugin filename="libgazebo_ros2_control.so" name="gazebo_ros2_control"><parameters>$(find ur_description)/config/controllers.yaml</parameters></plugin></gazebo>
"""))
# A floating joint: refused when building, and by `mimic check` without building.
one_joint("floating", "a floating joint.", inertial(0.1, 0.02, 0.02, 0.02),
          joint='<joint name="float" type="floating"><parent link="base"/><child link="l"/></joint>')
# Mesh URIs as exporters and Gazebo write them: percent-encoded (a space as %20) and model://.
write("meshes/cube 30.stl", box_stl(0.03, 0.03, 0.03), "wb")
one_joint("uri_forms", "a percent-encoded mesh path and a model:// URI (looked up as package:// is).",
          f"""{inertial(0.1, 0.03, 0.03, 0.03)}
    <visual><geometry><mesh filename="meshes/cube%2030.stl"/></geometry></visual>
    <collision><geometry><mesh filename="model://ur5_fixture_description/meshes/visual/shoulder_link.stl"/></geometry></collision>""")
print("fixtures written under", HERE)
