<?xml version="1.0"?>
<!-- ROBOTIS OP3, legs only: body_link and two 6-DOF legs, no meshes.
  Numbers from ROBOTIS op3_description (commit 0780e54, Apache-2.0): origins, axes
  (robotis_op3.structure.*leg.xacro) and masses, COMs, inertias (robotis_op3.inertia.xacro).
  Limits and the *_leg_end sole frames from ROBOTIS's C++ op3_kinematics_dynamics.
  Expand with robots.registry.expand_xacro (see README.md); its include resolves relative to the xacro file. -->
<robot xmlns:xacro="http://ros.org/wiki/xacro" name="robotis_op3_legs">

  <xacro:include filename="op3_leg.xacro"/>

  <link name="body_link">
    <inertial>
      <origin xyz="-0.01501 0.00013 0.06582"/>
      <mass value="1.34928"/>
      <inertia ixx="0.00340499" ixy="0.00000572" ixz="-0.00004256"
               iyy="0.00296939" iyz="-0.00000059" izz="0.00317331"/>
    </inertial>
  </link>

  <!-- inertial blocks in chain order: hip_yaw, hip_roll, hip_pitch, knee, ank_pitch, ank_roll -->
  <xacro:op3_leg side="l" s="1" parent="body_link" knee_lower="-0.1" knee_upper="0.7">
    <inertial>
      <origin xyz="-0.00157 0.00000 -0.00774"/>
      <mass value="0.01181"/>
      <inertia ixx="0.00000151" ixy="0.0" ixz="0.00000001" iyy="0.00000430" iyz="0.0" izz="0.00000412"/>
    </inertial>
    <inertial>
      <origin xyz="0.00388 0.00028 -0.01214"/>
      <mass value="0.17886"/>
      <inertia ixx="0.00004661" ixy="-0.00000101" ixz="-0.00000131" iyy="0.00012523" iyz="-0.00000006" izz="0.00010857"/>
    </inertial>
    <inertial>
      <origin xyz="0.00059 -0.01901 -0.08408"/>
      <mass value="0.11543"/>
      <inertia ixx="0.00010499" ixy="-0.00000001" ixz="-0.00000071" iyy="0.00009613" iyz="0.00000353" izz="0.00002493"/>
    </inertial>
    <inertial>
      <origin xyz="0.00000 -0.02151 -0.05500"/>
      <mass value="0.04015"/>
      <inertia ixx="0.00003715" ixy="0.0" ixz="0.0" iyy="0.00002751" iyz="0.0" izz="0.00001511"/>
    </inertial>
    <inertial>
      <origin xyz="-0.02022 -0.01872 0.01214"/>
      <mass value="0.17886"/>
      <inertia ixx="0.00004661" ixy="-0.00000101" ixz="0.00000131" iyy="0.00012523" iyz="0.00000006" izz="0.00010857"/>
    </inertial>
    <inertial>
      <origin xyz="0.02373 0.01037 -0.02760"/>
      <mass value="0.06934"/>
      <inertia ixx="0.00004034" ixy="-0.00000019" ixz="0.00000012" iyy="0.00007874" iyz="0.00000101" izz="0.00011579"/>
    </inertial>
  </xacro:op3_leg>

  <xacro:op3_leg side="r" s="-1" parent="body_link" knee_lower="-0.7" knee_upper="0.1">
    <inertial>
      <origin xyz="-0.00157 0.00000 -0.00774"/>
      <mass value="0.01181"/>
      <inertia ixx="0.00000151" ixy="0.0" ixz="0.00000001" iyy="0.00000430" iyz="0.0" izz="0.00000412"/>
    </inertial>
    <inertial>
      <origin xyz="0.00388 -0.00028 -0.01214"/>
      <mass value="0.17886"/>
      <inertia ixx="0.00004661" ixy="0.00000101" ixz="-0.00000131" iyy="0.00012523" iyz="0.00000006" izz="0.00010857"/>
    </inertial>
    <inertial>
      <origin xyz="0.00059 0.01901 -0.08408"/>
      <mass value="0.11543"/>
      <inertia ixx="0.00010499" ixy="0.00000001" ixz="-0.00000071" iyy="0.00009613" iyz="-0.00000353" izz="0.00002493"/>
    </inertial>
    <inertial>
      <origin xyz="0.00000 0.02151 -0.05500"/>
      <mass value="0.04015"/>
      <inertia ixx="0.00003715" ixy="0.0" ixz="0.0" iyy="0.00002751" iyz="0.0" izz="0.00001511"/>
    </inertial>
    <inertial>
      <origin xyz="-0.02022 0.01872 0.01214"/>
      <mass value="0.17886"/>
      <inertia ixx="0.00004661" ixy="0.00000101" ixz="0.00000131" iyy="0.00012523" iyz="-0.00000006" izz="0.00010857"/>
    </inertial>
    <inertial>
      <origin xyz="0.02373 -0.01037 -0.02760"/>
      <mass value="0.06934"/>
      <inertia ixx="0.00004034" ixy="0.00000019" ixz="0.00000012" iyy="0.00007874" iyz="-0.00000101" izz="0.00011579"/>
    </inertial>
  </xacro:op3_leg>

</robot>
