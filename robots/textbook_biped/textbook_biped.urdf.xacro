<?xml version="1.0"?>
<!-- The biped of Kajita et al., "Introduction to Humanoid Robotics", chapter 2
  (Figs. 2.19/2.20, SetupBipedRobot.m): hip yaw/roll/pitch axes z/x/y meeting at
  (0, +-0.1, 0) from BODY, 0.3 m thigh, 0.3 m shank, ankle pitch/roll y/x meeting,
  sole at the ankle. Same axes on both legs (no mirroring). Masses as in
  SetupBipedRobot.m, as point masses at each link's origin. See README.md. -->
<robot xmlns:xacro="http://ros.org/wiki/xacro" name="textbook_biped">

  <!-- joint limits: +-pi for every joint (the textbook model has none) -->
  <xacro:property name="lim" value="${pi}"/>

  <xacro:macro name="point_mass" params="m">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="${m}"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </xacro:macro>

  <xacro:macro name="tb_joint" params="name parent child xyz axis mass">
    <joint name="${name}" type="revolute">
      <parent link="${parent}"/>
      <child link="${child}"/>
      <origin xyz="${xyz}" rpy="0 0 0"/>
      <axis xyz="${axis}"/>
      <limit effort="1000" velocity="100" lower="${-lim}" upper="${lim}"/>
    </joint>
    <link name="${child}">
      <xacro:point_mass m="${mass}"/>
    </link>
  </xacro:macro>

  <!-- side: "r" or "l"; y: lateral hip offset (right -0.1, left +0.1) -->
  <xacro:macro name="tb_leg" params="side y">
    <xacro:tb_joint name="${side}_hip_yaw" parent="BODY" child="${side}_hip_yaw_link"
        xyz="0 ${y} 0" axis="0 0 1" mass="5"/>
    <xacro:tb_joint name="${side}_hip_roll" parent="${side}_hip_yaw_link" child="${side}_hip_roll_link"
        xyz="0 0 0" axis="1 0 0" mass="1"/>
    <xacro:tb_joint name="${side}_hip_pitch" parent="${side}_hip_roll_link" child="${side}_hip_pitch_link"
        xyz="0 0 0" axis="0 1 0" mass="5"/>
    <xacro:tb_joint name="${side}_knee" parent="${side}_hip_pitch_link" child="${side}_knee_link"
        xyz="0 0 -0.3" axis="0 1 0" mass="1"/>
    <xacro:tb_joint name="${side}_ank_pitch" parent="${side}_knee_link" child="${side}_ank_pitch_link"
        xyz="0 0 -0.3" axis="0 1 0" mass="6"/>
    <xacro:tb_joint name="${side}_ank_roll" parent="${side}_ank_pitch_link" child="${side}_ank_roll_link"
        xyz="0 0 0" axis="1 0 0" mass="2"/>
    <joint name="${side}_foot_joint" type="fixed">
      <parent link="${side}_ank_roll_link"/>
      <child link="${side}_foot"/>
      <origin xyz="0 0 0" rpy="0 0 0"/>
    </joint>
    <link name="${side}_foot"/>
  </xacro:macro>

  <link name="BODY">
    <xacro:point_mass m="10"/>
  </link>
  <xacro:tb_leg side="r" y="-0.1"/>
  <xacro:tb_leg side="l" y="0.1"/>

</robot>
