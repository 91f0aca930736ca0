<?xml version="1.0"?>
<!-- A small branching tree (a torso with two 2-link arms and a fixed head) for
     testing trees, fixed-joint merging and mixed joint types. Written for the tests. -->
<robot name="branched">
  <link name="base"/>
  <link name="torso">
    <inertial><origin xyz="0 0 0.2" rpy="0.1 0 0"/><mass value="5"/>
      <inertia ixx="0.2" ixy="0.01" ixz="0" iyy="0.25" iyz="0.02" izz="0.1"/></inertial>
  </link>
  <link name="head">
    <inertial><origin xyz="0 0.01 0.08"/><mass value="1.5"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.008"/></inertial>
  </link>
  <link name="left_upper">
    <inertial><origin xyz="0.15 0 0" rpy="0 0.2 0.3"/><mass value="1.2"/>
      <inertia ixx="0.002" ixy="0" ixz="0.0003" iyy="0.01" iyz="0" izz="0.011"/></inertial>
  </link>
  <link name="left_lower">
    <inertial><origin xyz="0.12 0.01 0"/><mass value="0.8"/>
      <inertia ixx="0.001" ixy="0.0001" ixz="0" iyy="0.006" iyz="0" izz="0.0065"/></inertial>
  </link>
  <link name="left_hand"/>
  <link name="right_upper">
    <inertial><origin xyz="0.15 0 0.01"/><mass value="1.1"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.009" iyz="0" izz="0.01"/></inertial>
  </link>
  <link name="right_slider">
    <inertial><origin xyz="0.05 0 0"/><mass value="0.5"/>
      <inertia ixx="0.0005" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/></inertial>
  </link>
  <joint name="waist" type="revolute">
    <parent link="base"/><child link="torso"/>
    <origin xyz="0 0 0.5" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="100" velocity="3"/>
  </joint>
  <joint name="neck_fixed" type="fixed">
    <parent link="torso"/><child link="head"/><origin xyz="0 0 0.45" rpy="0 0 0.4"/>
  </joint>
  <joint name="left_shoulder" type="revolute">
    <parent link="torso"/><child link="left_upper"/>
    <origin xyz="0 0.2 0.4" rpy="0.3 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="50" velocity="3"/>
  </joint>
  <joint name="left_elbow" type="revolute">
    <parent link="left_upper"/><child link="left_lower"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0.6 0 0.8"/>
    <limit lower="-3" upper="3" effort="30" velocity="3"/>
  </joint>
  <joint name="left_wrist_fixed" type="fixed">
    <parent link="left_lower"/><child link="left_hand"/><origin xyz="0.25 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="right_shoulder" type="continuous">
    <parent link="torso"/><child link="right_upper"/>
    <origin xyz="0 -0.2 0.4" rpy="-0.3 0 0"/><axis xyz="1 0 0"/>
  </joint>
  <joint name="right_extend" type="prismatic">
    <parent link="right_upper"/><child link="right_slider"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0.2" effort="80" velocity="0.5"/>
  </joint>
</robot>
