<?xml version="1.0"?>
<!--
  RABBIT-like planar five-link walker of Saglam & Byl (ICRA 2013), Table I: model "literal".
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

  <link name="torso">
    <inertial>
      <origin xyz="0 0 0.24"/>
      <mass value="12.0"/>
      <inertia ixx="1.33" ixy="0" ixz="0" iyy="1.33" iyz="0" izz="1.33"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.315"/>
      <geometry><box size="0.06 0.06 0.63"/></geometry>
      <material name="torso_grey"/>
    </visual>
    <visual>
      <origin xyz="0 0 0"/>
      <geometry><sphere radius="0.04"/></geometry>
      <material name="torso_grey"/>
    </visual>
  </link>
  <link name="torso_top"/>
  <joint name="torso_top" type="fixed">
    <parent link="torso"/>
    <child link="torso_top"/>
    <origin xyz="0 0 0.63"/>
  </joint>

  <link name="femur_a">
    <inertial>
      <origin xyz="0 0 -0.11"/>
      <mass value="6.8"/>
      <inertia ixx="0.47" ixy="0" ixz="0" iyy="0.47" iyz="0" izz="0.47"/>
    </inertial>
    <visual>
      <origin xyz="0 0.02 -0.2"/>
      <geometry><box size="0.04 0.02 0.4"/></geometry>
      <material name="leg_a_blue"/>
    </visual>
  </link>
  <link name="tip_a">
    <inertial>
      <origin xyz="0 0 -0.24"/>
      <mass value="3.2"/>
      <inertia ixx="0.2" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.2"/>
    </inertial>
    <visual>
      <origin xyz="0 0.02 -0.2"/>
      <geometry><box size="0.03 0.02 0.4"/></geometry>
      <material name="leg_a_blue"/>
    </visual>
  </link>
  <link name="foot_a">
    <visual>
      <geometry><sphere radius="0.02"/></geometry>
      <material name="foot_black"/>
    </visual>
  </link>
  <joint name="hip_a" type="revolute">
    <parent link="torso"/>
    <child link="femur_a"/>
    <origin xyz="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit effort="1e6" velocity="1e6" lower="-1e6" upper="1e6"/>
  </joint>
  <joint name="knee_a" type="revolute">
    <parent link="femur_a"/>
    <child link="tip_a"/>
    <origin xyz="0 0 -0.4"/>
    <axis xyz="0 -1 0"/>
    <limit effort="1e6" velocity="1e6" lower="-1e6" upper="1e6"/>
  </joint>
  <joint name="foot_a" type="fixed">
    <parent link="tip_a"/>
    <child link="foot_a"/>
    <origin xyz="0 0 -0.4"/>
  </joint>

  <link name="femur_b">
    <inertial>
      <origin xyz="0 0 -0.11"/>
      <mass value="6.8"/>
      <inertia ixx="0.47" ixy="0" ixz="0" iyy="0.47" iyz="0" izz="0.47"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.02 -0.2"/>
      <geometry><box size="0.04 0.02 0.4"/></geometry>
      <material name="leg_b_red"/>
    </visual>
  </link>
  <link name="tip_b">
    <inertial>
      <origin xyz="0 0 -0.24"/>
      <mass value="3.2"/>
      <inertia ixx="0.2" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.2"/>
    </inertial>
    <visual>
      <origin xyz="0 -0.02 -0.2"/>
      <geometry><box size="0.03 0.02 0.4"/></geometry>
      <material name="leg_b_red"/>
    </visual>
  </link>
  <link name="foot_b">
    <visual>
      <geometry><sphere radius="0.02"/></geometry>
      <material name="foot_black"/>
    </visual>
  </link>
  <joint name="hip_b" type="revolute">
    <parent link="torso"/>
    <child link="femur_b"/>
    <origin xyz="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit effort="1e6" velocity="1e6" lower="-1e6" upper="1e6"/>
  </joint>
  <joint name="knee_b" type="revolute">
    <parent link="femur_b"/>
    <child link="tip_b"/>
    <origin xyz="0 0 -0.4"/>
    <axis xyz="0 -1 0"/>
    <limit effort="1e6" velocity="1e6" lower="-1e6" upper="1e6"/>
  </joint>
  <joint name="foot_b" type="fixed">
    <parent link="tip_b"/>
    <child link="foot_b"/>
    <origin xyz="0 0 -0.4"/>
  </joint>
</robot>
