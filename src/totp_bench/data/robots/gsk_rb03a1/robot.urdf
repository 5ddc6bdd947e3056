<?xml version="1.0"?>
<!-- GSK-RB03A1-class 6R arm (NOT the real robot: see robots/gsk_rb03a1/README.md and
     shared reference robot-gsk-rb03a1.md). Kinematics: modified DH of the public
     robotkinematicscatalogue entry (d1 used once). Inertials: ABB IRB 120 CAD values moved onto
     these frames (low-medium confidence). The 3 kg payload is a fixed link at (0.05, 0, 0) in
     link_6. velocity/effort here are informative copies: robot.toml (the drives) is authoritative. -->
<robot name="gsk_rb03a1">
  <link name="base_link"/>
  <link name="link_1">
    <inertial>
      <origin xyz="0.02 0 0.298" rpy="0 0 0"/>
      <mass value="3.067"/>
      <inertia ixx="0.0178" iyy="0.018" izz="0.0105" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="joint_1" type="revolute">
    <parent link="base_link"/>
    <child link="link_1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.617994" upper="2.617994" velocity="5.236" effort="267.6"/>
  </joint>
  <link name="link_2">
    <inertial>
      <origin xyz="0.0007 -0.0019 0.09" rpy="0 0 0"/>
      <mass value="3.909"/>
      <inertia ixx="0.0477" iyy="0.0329" izz="0.0205" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0.045 0 0.3625" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.890118" upper="2.513274" velocity="5.236" effort="267.6"/>
  </joint>
  <link name="link_3">
    <inertial>
      <origin xyz="0.0208 0.001 0.0203" rpy="0 0 0"/>
      <mass value="2.944"/>
      <inertia ixx="0.0084" iyy="0.0167" izz="0.0127" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0 0 0.24" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.286381" upper="1.117011" velocity="6.283" effort="111.0"/>
  </joint>
  <link name="link_4">
    <inertial>
      <origin xyz="0.205 0.00015 0.0004" rpy="0 0 0"/>
      <mass value="1.328"/>
      <inertia ixx="0.00237" iyy="0.00335" izz="0.00439" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/>
    <child link="link_4"/>
    <origin xyz="0 0 0.0245" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.617994" upper="2.617994" velocity="7.854" effort="44.56"/>
  </joint>
  <link name="link_5">
    <inertial>
      <origin xyz="-0.0011 0 0" rpy="0 0 0"/>
      <mass value="0.546"/>
      <inertia ixx="0.000405" iyy="0.000893" izz="0.000815" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/>
    <child link="link_5"/>
    <origin xyz="0.276 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.094395" upper="2.094395" velocity="7.854" effort="44.56"/>
  </joint>
  <link name="link_6">
    <inertial>
      <origin xyz="-0.007 0 0" rpy="0 0 0"/>
      <mass value="0.137"/>
      <inertia ixx="2.7e-05" iyy="1.7e-05" izz="1.7e-05" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/>
    <child link="link_6"/>
    <origin xyz="0.092 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-6.283185" upper="6.283185" velocity="12.566" effort="27.85"/>
  </joint>
  <link name="payload">
    <inertial>
      <origin xyz="0.05 0 0" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.002" iyy="0.002" izz="0.002" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="payload_joint" type="fixed">
    <parent link="link_6"/>
    <child link="payload"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tool0"/>
  <joint name="tool0_joint" type="fixed">
    <parent link="link_6"/>
    <child link="tool0"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
</robot>
