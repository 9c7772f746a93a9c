<?xml version="1.0" ?>
<!-- GENERATED from robots/textbook_biped/textbook_biped.urdf.xacro by robots.registry.expand_xacro: do not edit by hand. Regenerate: python -c "import robots; robots.regenerate_urdfs()" -->
<!-- The biped of Kajita et al., "Introduction to Humanoid Robotics", chapter 2
  (Figs. 2.19/2.20, SetupBipedRobot.m): hip yaw/roll/pitch axes z/x/y meeting at
  (0, +-0.1, 0) from BODY, 0.3 m thigh, 0.3 m shank, ankle pitch/roll y/x meeting,
  sole at the ankle. Same axes on both legs (no mirroring). Masses as in
  SetupBipedRobot.m, as point masses at each link's origin. See README.md. -->
<robot name="textbook_biped">
  <link name="BODY">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="10"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="r_hip_yaw" type="revolute">
    <parent link="BODY"/>
    <child link="r_hip_yaw_link"/>
    <origin rpy="0 0 0" xyz="0 -0.1 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="1000" lower="-3.141592653589793" upper="3.141592653589793" velocity="100"/>
  </joint>
  <link name="r_hip_yaw_link">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="5"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="r_hip_roll" type="revolute">
    <parent link="r_hip_yaw_link"/>
    <child link="r_hip_roll_link"/>
    <origin rpy="0 0 0" xyz="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit effort="1000" lower="-3.141592653589793" upper="3.141592653589793" velocity="100"/>
  </joint>
  <link name="r_hip_roll_link">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="r_hip_pitch" type="revolute">
    <parent link="r_hip_roll_link"/>
    <child link="r_hip_pitch_link"/>
    <origin rpy="0 0 0" xyz="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="1000" lower="-3.141592653589793" upper="3.141592653589793" velocity="100"/>
  </joint>
  <link name="r_hip_pitch_link">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="5"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="r_knee" type="revolute">
    <parent link="r_hip_pitch_link"/>
    <child link="r_knee_link"/>
    <origin rpy="0 0 0" xyz="0 0 -0.3"/>
    <axis xyz="0 1 0"/>
    <limit effort="1000" lower="-3.141592653589793" upper="3.141592653589793" velocity="100"/>
  </joint>
  <link name="r_knee_link">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="r_ank_pitch" type="revolute">
    <parent link="r_knee_link"/>
    <child link="r_ank_pitch_link"/>
    <origin rpy="0 0 0" xyz="0 0 -0.3"/>
    <axis xyz="0 1 0"/>
    <limit effort="1000" lower="-3.141592653589793" upper="3.141592653589793" velocity="100"/>
  </joint>
  <link name="r_ank_pitch_link">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="6"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="r_ank_roll" type="revolute">
    <parent link="r_ank_pitch_link"/>
    <child link="r_ank_roll_link"/>
    <origin rpy="0 0 0" xyz="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit effort="1000" lower="-3.141592653589793" upper="3.141592653589793" velocity="100"/>
  </joint>
  <link name="r_ank_roll_link">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="r_foot_joint" type="fixed">
    <parent link="r_ank_roll_link"/>
    <child link="r_foot"/>
    <origin rpy="0 0 0" xyz="0 0 0"/>
  </joint>
  <link name="r_foot"/>
  <joint name="l_hip_yaw" type="revolute">
    <parent link="BODY"/>
    <child link="l_hip_yaw_link"/>
    <origin rpy="0 0 0" xyz="0 0.1 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="1000" lower="-3.141592653589793" upper="3.141592653589793" velocity="100"/>
  </joint>
  <link name="l_hip_yaw_link">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="5"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="l_hip_roll" type="revolute">
    <parent link="l_hip_yaw_link"/>
    <child link="l_hip_roll_link"/>
    <origin rpy="0 0 0" xyz="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit effort="1000" lower="-3.141592653589793" upper="3.141592653589793" velocity="100"/>
  </joint>
  <link name="l_hip_roll_link">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="l_hip_pitch" type="revolute">
    <parent link="l_hip_roll_link"/>
    <child link="l_hip_pitch_link"/>
    <origin rpy="0 0 0" xyz="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="1000" lower="-3.141592653589793" upper="3.141592653589793" velocity="100"/>
  </joint>
  <link name="l_hip_pitch_link">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="5"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="l_knee" type="revolute">
    <parent link="l_hip_pitch_link"/>
    <child link="l_knee_link"/>
    <origin rpy="0 0 0" xyz="0 0 -0.3"/>
    <axis xyz="0 1 0"/>
    <limit effort="1000" lower="-3.141592653589793" upper="3.141592653589793" velocity="100"/>
  </joint>
  <link name="l_knee_link">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="1"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="l_ank_pitch" type="revolute">
    <parent link="l_knee_link"/>
    <child link="l_ank_pitch_link"/>
    <origin rpy="0 0 0" xyz="0 0 -0.3"/>
    <axis xyz="0 1 0"/>
    <limit effort="1000" lower="-3.141592653589793" upper="3.141592653589793" velocity="100"/>
  </joint>
  <link name="l_ank_pitch_link">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="6"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="l_ank_roll" type="revolute">
    <parent link="l_ank_pitch_link"/>
    <child link="l_ank_roll_link"/>
    <origin rpy="0 0 0" xyz="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit effort="1000" lower="-3.141592653589793" upper="3.141592653589793" velocity="100"/>
  </joint>
  <link name="l_ank_roll_link">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="2"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>
    </inertial>
  </link>
  <joint name="l_foot_joint" type="fixed">
    <parent link="l_ank_roll_link"/>
    <child link="l_foot"/>
    <origin rpy="0 0 0" xyz="0 0 0"/>
  </joint>
  <link name="l_foot"/>
</robot>
