"""The walker's URDF written from `ModelParameters` (Table I): one template, any model variant.

`models/rabbit.urdf` is this template filled with the literal reading (`models/literal.toml`);
a test checks that the committed file is exactly what `render_urdf` writes for it. Every other
model variant gets its URDF the same way, so the Drake diagram (which parses this text) and
the compiled map (which reads the same `ModelParameters`) see one model.

Frames: every link frame sits at the link's proximal joint with +z pointing from the distal end
to the proximal joint for the legs (a leg hangs along -z) and from the hip to the head for the
torso; every joint turns about -y (counterclockwise in the x-z view). Only the inertia about y
enters the planar dynamics; ixx = izz = iyy keeps the tensor physically valid. Feet and the
torso top are massless welded marker links whose joint origins give the tip and torso lengths.
"""
from __future__ import annotations

from .parameters import ModelParameters

HEADER = """<?xml version="1.0"?>
<!--
  RABBIT-like planar five-link walker of Saglam & Byl (ICRA 2013), Table I: model "{name}".
  Written by fivelink_drake.model.urdf_text.render_urdf from the model file; do not edit by
  hand (edit the model file, then `python -m fivelink_drake.model.spec`).

  Frames: every link frame sits at the link's proximal joint with +z pointing from the
  distal end to the proximal joint for the legs (a leg hangs along -z) and from the hip to
  the head for the torso. The robot moves in the world x-z plane; every joint turns about
  -y, so a positive angle is counterclockwise when the plane is seen with x to the right
  and z up (the paper's Fig. 1 convention).

  Only the inertia about y enters the planar dynamics; ixx = izz = iyy keeps the tensor
  physically valid.
  Leg "a" is blue, leg "b" is red; feet and the torso top are massless welded marker links
  whose joint origins give the tip and torso lengths.
-->
<robot name="rabbit">
  <material name="torso_grey"><color rgba="0.55 0.55 0.6 1"/></material>
  <material name="leg_a_blue"><color rgba="0.15 0.35 0.85 1"/></material>
  <material name="leg_b_red"><color rgba="0.85 0.2 0.15 1"/></material>
  <material name="foot_black"><color rgba="0.1 0.1 0.1 1"/></material>
"""

LINK = """
  <link name="{link}">
    <inertial>
      <origin xyz="0 0 {com_z}"/>
      <mass value="{mass}"/>
      <inertia ixx="{inertia}" ixy="0" ixz="0" iyy="{inertia}" iyz="0" izz="{inertia}"/>
    </inertial>
    <visual>
      <origin xyz="0 {y} {mid_z}"/>
      <geometry><box size="{width} {depth} {length}"/></geometry>
      <material name="{material}"/>
    </visual>{extra}
  </link>"""

TORSO_EXTRA = """
    <visual>
      <origin xyz="0 0 0"/>
      <geometry><sphere radius="0.04"/></geometry>
      <material name="torso_grey"/>
    </visual>"""

TORSO_TOP = """
  <link name="torso_top"/>
  <joint name="torso_top" type="fixed">
    <parent link="torso"/>
    <child link="torso_top"/>
    <origin xyz="0 0 {l_torso}"/>
  </joint>
"""

LEG_JOINTS = """
  <link name="foot_{leg}">
    <visual>
      <geometry><sphere radius="0.02"/></geometry>
      <material name="foot_black"/>
    </visual>
  </link>
  <joint name="hip_{leg}" type="revolute">
    <parent link="torso"/>
    <child link="femur_{leg}"/>
    <origin xyz="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit effort="1e6" velocity="1e6" lower="-1e6" upper="1e6"/>
  </joint>
  <joint name="knee_{leg}" type="revolute">
    <parent link="femur_{leg}"/>
    <child link="tip_{leg}"/>
    <origin xyz="0 0 -{l_femur}"/>
    <axis xyz="0 -1 0"/>
    <limit effort="1e6" velocity="1e6" lower="-1e6" upper="1e6"/>
  </joint>
  <joint name="foot_{leg}" type="fixed">
    <parent link="tip_{leg}"/>
    <child link="foot_{leg}"/>
    <origin xyz="0 0 -{l_tip}"/>
  </joint>
"""


def _link(name, mass, inertia, com_z, length, width, y, material, extra="") -> str:
    """One link: its inertial (COM at com_z on the link's axis) and a box along it (up for the
    torso, com_z > 0; down for a leg)."""
    mid_z = length / 2 if name == "torso" else -length / 2
    return LINK.format(link=name, mass=repr(mass), inertia=repr(inertia), com_z=repr(com_z), y=y,
                       mid_z=repr(mid_z), width=width, depth=width if name == "torso" else "0.02",
                       length=repr(length), material=material, extra=extra)


def render_urdf(params: ModelParameters, name: str = "literal") -> str:
    """The URDF text of the walker with Table I `params` (numbers written in shortest
    round-trip form, so the plant parsed from it holds exactly these doubles)."""
    p = params
    parts = [HEADER.format(name=name),
             _link("torso", p.m_torso, p.I_torso, p.p_torso, p.l_torso, "0.06", "0", "torso_grey", TORSO_EXTRA),
             TORSO_TOP.format(l_torso=repr(p.l_torso))]
    for leg, y, material in (("a", "0.02", "leg_a_blue"), ("b", "-0.02", "leg_b_red")):
        parts += [_link(f"femur_{leg}", p.m_femur, p.I_femur, -p.p_femur, p.l_femur, "0.04", y, material),
                  _link(f"tip_{leg}", p.m_tip, p.I_tip, -p.p_tip, p.l_tip, "0.03", y, material),
                  LEG_JOINTS.format(leg=leg, l_femur=repr(p.l_femur), l_tip=repr(p.l_tip))]
    return "".join(parts) + "</robot>\n"

