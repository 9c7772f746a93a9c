<?xml version="1.0" ?>
<!-- GENERATED from robots/op3/op3_legs.urdf.xacro by robots.registry.expand_xacro: do not edit by hand. Regenerate: python -c "import robots; robots.regenerate_urdfs()" -->
<!-- ROBOTIS OP3, legs only: body_link and two 6-DOF legs, no meshes.
  Numbers from ROBOTIS op3_description (commit 0780e54, Apache-2.0): origins, axes
  (robotis_op3.structure.*leg.xacro) and masses, COMs, inertias (robotis_op3.inertia.xacro).
  Limits and the *_leg_end sole frames from ROBOTIS's C++ op3_kinematics_dynamics.
  Expand with robots.registry.expand_xacro (see README.md); its include resolves relative to the xacro file. -->
<robot name="robotis_op3_legs">
  <link name="body_link">
    <inertial>
      <origin xyz="-0.01501 0.00013 0.06582"/>
      <mass value="1.34928"/>
      <inertia ixx="0.00340499" ixy="0.00000572" ixz="-0.00004256" iyy="0.00296939" iyz="-0.00000059" izz="0.00317331"/>
    </inertial>
  </link>
  <joint name="l_hip_yaw" type="revolute">
    <parent link="body_link"/>
    <child link="l_hip_yaw_link"/>
    <origin rpy="0 0 0" xyz="0 0.035 0"/>
    <axis xyz="0 0 -1"/>
    <limit effort="1000" lower="-1.413716694115407" upper="1.413716694115407" velocity="100"/>
    <dynamics damping="0.1" friction="0.0"/>
  </joint>
  <link name="l_hip_yaw_link">
    <inertial>
      <origin xyz="-0.00157 0.00000 -0.00774"/>
      <mass value="0.01181"/>
      <inertia ixx="0.00000151" ixy="0.0" ixz="0.00000001" iyy="0.00000430" iyz="0.0" izz="0.00000412"/>
    </inertial>
  </link>
  <joint name="l_hip_roll" type="revolute">
    <parent link="l_hip_yaw_link"/>
    <child link="l_hip_roll_link"/>
    <origin rpy="0 0 0" xyz="-0.024 0 -0.0285"/>
    <axis xyz="-1 0 0"/>
    <limit effort="1000" lower="-0.9424777960769379" upper="0.9424777960769379" velocity="100"/>
    <dynamics damping="0.1" friction="0.0"/>
  </joint>
  <link name="l_hip_roll_link">
    <inertial>
      <origin xyz="0.00388 0.00028 -0.01214"/>
      <mass value="0.17886"/>
      <inertia ixx="0.00004661" ixy="-0.00000101" ixz="-0.00000131" iyy="0.00012523" iyz="-0.00000006" izz="0.00010857"/>
    </inertial>
  </link>
  <joint name="l_hip_pitch" type="revolute">
    <parent link="l_hip_roll_link"/>
    <child link="l_hip_pitch_link"/>
    <origin rpy="0 0 0" xyz="0.0241 0.019 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="1000" lower="-1.2566370614359172" upper="1.2566370614359172" velocity="100"/>
    <dynamics damping="0.1" friction="0.0"/>
  </joint>
  <link name="l_hip_pitch_link">
    <inertial>
      <origin xyz="0.00059 -0.01901 -0.08408"/>
      <mass value="0.11543"/>
      <inertia ixx="0.00010499" ixy="-0.00000001" ixz="-0.00000071" iyy="0.00009613" iyz="0.00000353" izz="0.00002493"/>
    </inertial>
  </link>
  <joint name="l_knee" type="revolute">
    <parent link="l_hip_pitch_link"/>
    <child link="l_knee_link"/>
    <origin rpy="0 0 0" xyz="0 0 -0.11015"/>
    <axis xyz="0 1 0"/>
    <limit effort="1000" lower="-0.3141592653589793" upper="2.199114857512855" velocity="100"/>
    <dynamics damping="0.1" friction="0.0"/>
  </joint>
  <link name="l_knee_link">
    <inertial>
      <origin xyz="0.00000 -0.02151 -0.05500"/>
      <mass value="0.04015"/>
      <inertia ixx="0.00003715" ixy="0.0" ixz="0.0" iyy="0.00002751" iyz="0.0" izz="0.00001511"/>
    </inertial>
  </link>
  <joint name="l_ank_pitch" type="revolute">
    <parent link="l_knee_link"/>
    <child link="l_ank_pitch_link"/>
    <origin rpy="0 0 0" xyz="0 0 -0.11"/>
    <axis xyz="0 -1 0"/>
    <limit effort="1000" lower="-1.413716694115407" upper="1.413716694115407" velocity="100"/>
    <dynamics damping="0.1" friction="0.0"/>
  </joint>
  <link name="l_ank_pitch_link">
    <inertial>
      <origin xyz="-0.02022 -0.01872 0.01214"/>
      <mass value="0.17886"/>
      <inertia ixx="0.00004661" ixy="-0.00000101" ixz="0.00000131" iyy="0.00012523" iyz="0.00000006" izz="0.00010857"/>
    </inertial>
  </link>
  <joint name="l_ank_roll" type="revolute">
    <parent link="l_ank_pitch_link"/>
    <child link="l_ank_roll_link"/>
    <origin rpy="0 0 0" xyz="-0.0241 -0.019 0"/>
    <axis xyz="1 0 0"/>
    <limit effort="1000" lower="-1.413716694115407" upper="1.413716694115407" velocity="100"/>
    <dynamics damping="0.1" friction="0.0"/>
  </joint>
  <link name="l_ank_roll_link">
    <inertial>
      <origin xyz="0.02373 0.01037 -0.02760"/>
      <mass value="0.06934"/>
      <inertia ixx="0.00004034" ixy="-0.00000019" ixz="0.00000012" iyy="0.00007874" iyz="0.00000101" izz="0.00011579"/>
    </inertial>
  </link>
  <!-- sole frame of ROBOTIS's C++ kinematics (not in the upstream URDF); massless -->
  <joint name="l_leg_end_joint" type="fixed">
    <parent link="l_ank_roll_link"/>
    <child link="l_leg_end"/>
    <origin rpy="0 0 0" xyz="0.024 0 -0.0305"/>
  </joint>
  <link name="l_leg_end"/>
  <joint name="r_hip_yaw" type="revolute">
    <parent link="body_link"/>
    <child link="r_hip_yaw_link"/>
    <origin rpy="0 0 0" xyz="0 -0.035 0"/>
    <axis xyz="0 0 -1"/>
    <limit effort="1000" lower="-1.413716694115407" upper="1.413716694115407" velocity="100"/>
    <dynamics damping="0.1" friction="0.0"/>
  </joint>
  <link name="r_hip_yaw_link">
    <inertial>
      <origin xyz="-0.00157 0.00000 -0.00774"/>
      <mass value="0.01181"/>
      <inertia ixx="0.00000151" ixy="0.0" ixz="0.00000001" iyy="0.00000430" iyz="0.0" izz="0.00000412"/>
    </inertial>
  </link>
  <joint name="r_hip_roll" type="revolute">
    <parent link="r_hip_yaw_link"/>
    <child link="r_hip_roll_link"/>
    <origin rpy="0 0 0" xyz="-0.024 0 -0.0285"/>
    <axis xyz="-1 0 0"/>
    <limit effort="1000" lower="-0.9424777960769379" upper="0.9424777960769379" velocity="100"/>
    <dynamics damping="0.1" friction="0.0"/>
  </joint>
  <link name="r_hip_roll_link">
    <inertial>
      <origin xyz="0.00388 -0.00028 -0.01214"/>
      <mass value="0.17886"/>
      <inertia ixx="0.00004661" ixy="0.00000101" ixz="-0.00000131" iyy="0.00012523" iyz="0.00000006" izz="0.00010857"/>
    </inertial>
  </link>
  <joint name="r_hip_pitch" type="revolute">
    <parent link="r_hip_roll_link"/>
    <child link="r_hip_pitch_link"/>
    <origin rpy="0 0 0" xyz="0.0241 -0.019 0"/>
    <axis xyz="0 -1 0"/>
    <limit effort="1000" lower="-1.2566370614359172" upper="1.2566370614359172" velocity="100"/>
    <dynamics damping="0.1" friction="0.0"/>
  </joint>
  <link name="r_hip_pitch_link">
    <inertial>
      <origin xyz="0.00059 0.01901 -0.08408"/>
      <mass value="0.11543"/>
      <inertia ixx="0.00010499" ixy="0.00000001" ixz="-0.00000071" iyy="0.00009613" iyz="-0.00000353" izz="0.00002493"/>
    </inertial>
  </link>
  <joint name="r_knee" type="revolute">
    <parent link="r_hip_pitch_link"/>
    <child link="r_knee_link"/>
    <origin rpy="0 0 0" xyz="0 0 -0.11015"/>
    <axis xyz="0 -1 0"/>
    <limit effort="1000" lower="-2.199114857512855" upper="0.3141592653589793" velocity="100"/>
    <dynamics damping="0.1" friction="0.0"/>
  </joint>
  <link name="r_knee_link">
    <inertial>
      <origin xyz="0.00000 0.02151 -0.05500"/>
      <mass value="0.04015"/>
      <inertia ixx="0.00003715" ixy="0.0" ixz="0.0" iyy="0.00002751" iyz="0.0" izz="0.00001511"/>
    </inertial>
  </link>
  <joint name="r_ank_pitch" type="revolute">
    <parent link="r_knee_link"/>
    <child link="r_ank_pitch_link"/>
    <origin rpy="0 0 0" xyz="0 0 -0.11"/>
    <axis xyz="0 1 0"/>
    <limit effort="1000" lower="-1.413716694115407" upper="1.413716694115407" velocity="100"/>
    <dynamics damping="0.1" friction="0.0"/>
  </joint>
  <link name="r_ank_pitch_link">
    <inertial>
      <origin xyz="-0.02022 0.01872 0.01214"/>
      <mass value="0.17886"/>
      <inertia ixx="0.00004661" ixy="0.00000101" ixz="0.00000131" iyy="0.00012523" iyz="-0.00000006" izz="0.00010857"/>
    </inertial>
  </link>
  <joint name="r_ank_roll" type="revolute">
    <parent link="r_ank_pitch_link"/>
    <child link="r_ank_roll_link"/>
    <origin rpy="0 0 0" xyz="-0.0241 0.019 0"/>
    <axis xyz="1 0 0"/>
    <limit effort="1000" lower="-1.413716694115407" upper="1.413716694115407" velocity="100"/>
    <dynamics damping="0.1" friction="0.0"/>
  </joint>
  <link name="r_ank_roll_link">
    <inertial>
      <origin xyz="0.02373 -0.01037 -0.02760"/>
      <mass value="0.06934"/>
      <inertia ixx="0.00004034" ixy="0.00000019" ixz="0.00000012" iyy="0.00007874" iyz="-0.00000101" izz="0.00011579"/>
    </inertial>
  </link>
  <!-- sole frame of ROBOTIS's C++ kinematics (not in the upstream URDF); massless -->
  <joint name="r_leg_end_joint" type="fixed">
    <parent link="r_ank_roll_link"/>
    <child link="r_leg_end"/>
    <origin rpy="0 0 0" xyz="0.024 0 -0.0305"/>
  </joint>
  <link name="r_leg_end"/>
</robot>
