<?xml version="1.0"?>
<!-- One ROBOTIS OP3 leg (6 DOF), instantiated once per side by op3_legs.urdf.xacro.

  side    joint/link name prefix: "l" or "r"
  s       +1 for the left leg, -1 for the right leg (the right leg mirrors y)
  parent  link the hip-yaw joint hangs from
  knee_lower, knee_upper   knee limits in units of pi (they are not mirror images)
  six <inertial> blocks, in chain order hip_yaw ... ank_roll (per side, as upstream)

  Origins and axes as ROBOTIS op3_description (commit 0780e54); joint limits from
  ROBOTIS's C++ op3_kinematics_dynamics. See README.md for every deviation. -->
<robot xmlns:xacro="http://ros.org/wiki/xacro">

  <xacro:property name="effort" value="1000"/>
  <xacro:property name="velocity" value="100"/>

  <!-- a revolute joint with its child link; lower/upper in units of pi -->
  <xacro:macro name="op3_joint" params="name parent child xyz axis lower upper *inertial">
    <joint name="${name}" type="revolute">
      <parent link="${parent}"/>
      <child link="${child}"/>
      <origin xyz="${xyz}" rpy="0 0 0"/>
      <axis xyz="${axis}"/>
      <limit effort="${effort}" velocity="${velocity}" lower="${lower*pi}" upper="${upper*pi}"/>
      <dynamics damping="0.1" friction="0.0"/>
    </joint>
    <link name="${child}">
      <xacro:insert_block name="inertial"/>
    </link>
  </xacro:macro>

  <xacro:macro name="op3_leg"
      params="side s parent knee_lower knee_upper *hip_yaw *hip_roll *hip_pitch *knee *ank_pitch *ank_roll">
    <xacro:op3_joint name="${side}_hip_yaw" parent="${parent}" child="${side}_hip_yaw_link"
        xyz="0 ${0.035*s} 0" axis="0 0 -1" lower="-0.45" upper="0.45">
      <xacro:insert_block name="hip_yaw"/>
    </xacro:op3_joint>
    <xacro:op3_joint name="${side}_hip_roll" parent="${side}_hip_yaw_link" child="${side}_hip_roll_link"
        xyz="-0.024 0 -0.0285" axis="-1 0 0" lower="-0.3" upper="0.3">
      <xacro:insert_block name="hip_roll"/>
    </xacro:op3_joint>
    <xacro:op3_joint name="${side}_hip_pitch" parent="${side}_hip_roll_link" child="${side}_hip_pitch_link"
        xyz="0.0241 ${0.019*s} 0" axis="0 ${s} 0" lower="-0.4" upper="0.4">
      <xacro:insert_block name="hip_pitch"/>
    </xacro:op3_joint>
    <xacro:op3_joint name="${side}_knee" parent="${side}_hip_pitch_link" child="${side}_knee_link"
        xyz="0 0 -0.11015" axis="0 ${s} 0" lower="${knee_lower}" upper="${knee_upper}">
      <xacro:insert_block name="knee"/>
    </xacro:op3_joint>
    <xacro:op3_joint name="${side}_ank_pitch" parent="${side}_knee_link" child="${side}_ank_pitch_link"
        xyz="0 0 -0.11" axis="0 ${-s} 0" lower="-0.45" upper="0.45">
      <xacro:insert_block name="ank_pitch"/>
    </xacro:op3_joint>
    <xacro:op3_joint name="${side}_ank_roll" parent="${side}_ank_pitch_link" child="${side}_ank_roll_link"
        xyz="-0.0241 ${-0.019*s} 0" axis="1 0 0" lower="-0.45" upper="0.45">
      <xacro:insert_block name="ank_roll"/>
    </xacro:op3_joint>

    <!-- sole frame of ROBOTIS's C++ kinematics (not in the upstream URDF); massless -->
    <joint name="${side}_leg_end_joint" type="fixed">
      <parent link="${side}_ank_roll_link"/>
      <child link="${side}_leg_end"/>
      <origin xyz="0.024 0 -0.0305" rpy="0 0 0"/>
    </joint>
    <link name="${side}_leg_end"/>
  </xacro:macro>

</robot>
