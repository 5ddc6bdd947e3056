<?xml version="1.0"?>
<!-- Unimation PUMA 560: the standard-DH model of Corke & Armstrong-Helouvry 1994 ("A search for
     consensus among model parameters reported for the PUMA 560 robot", ICRA 1994), with the
     numbers of robotics-toolbox-python roboticstoolbox/models/DH/Puma560.py. See README.md.

     Standard DH, T_(i-1,i) = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i), turned into URDF by hand:
       URDF frame of link_i = DH frame i-1 turned by q_i about its z axis, so
       joint_i:  axis z, origin = the constant part of link i-1: xyz (a_(i-1), 0, d_(i-1)),
                 rpy (alpha_(i-1), 0, 0)   (joint_1: identity, the base frame is DH frame 0);
       inertial of link_i: the DH data are given in DH frame i, which sits at
                 xyz (a_i, 0, d_i), rpy (alpha_i, 0, 0) in the URDF frame of link_i, so
                 COM = (a_i, 0, d_i) + Rx(alpha_i) r_i, inertial rpy = (alpha_i, 0, 0), inertia
                 tensor (about the COM, DH frame i axes) copied unchanged;
       tool0 = DH frame 6 (a_6 = d_6 = alpha_6 = 0: the wrist centre, no flange offset).
     DH (m, rad): d = 0.672 0 0.15005 0.4318 0 0; a = 0 0.4318 0.0203 0 0 0;
                  alpha = pi/2 0 -pi/2 pi/2 -pi/2 0; offsets 0.
     Link 1 has m = 0 in the source (Armstrong found no value and it does not enter tau_1 once
     the inertia is taken about the link frame); only its Iyy = 0.35 kg m^2 (about the vertical
     joint-1 axis) matters.
     Joint limits: the toolbox qlim (Wang & Chen 1991). velocity/effort here are informative
     copies: robot.toml (the drives) is authoritative. Motor inertia is not in the URDF: the
     loader puts gear_ratio^2 * rotor_inertia into model.armature. -->
<robot name="puma560">
  <link name="base_link"/>
  <link name="link_1">
    <inertial>
      <origin xyz="0 0 0.672" rpy="1.5707963267948966 0 0"/>
      <mass value="0"/>
      <inertia ixx="0" iyy="0.35" izz="0" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="joint_1" type="revolute">
    <parent link="base_link"/>
    <child link="link_1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.792526803190927" upper="2.792526803190927" velocity="1.917" effort="97.6"/>
  </joint>
  <link name="link_2">
    <inertial>
      <origin xyz="0.068 0.006 0.2275" rpy="0 0 0"/>
      <mass value="17.4"/>
      <inertia ixx="0.13" iyy="0.524" izz="0.539" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0 0 0.672" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.7853981633974483" upper="3.9269908169872414" velocity="1.512" effort="186.4"/>
  </joint>
  <link name="link_3">
    <inertial>
      <origin xyz="0 0.07 0.16415" rpy="-1.5707963267948966 0 0"/>
      <mass value="4.8"/>
      <inertia ixx="0.066" iyy="0.086" izz="0.0125" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0.4318 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.9269908169872414" upper="0.7853981633974483" velocity="2.402" effort="89.4"/>
  </joint>
  <link name="link_4">
    <inertial>
      <origin xyz="0 0 0.4508" rpy="1.5707963267948966 0 0"/>
      <mass value="0.82"/>
      <inertia ixx="1.8e-3" iyy="1.3e-3" izz="1.8e-3" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/>
    <child link="link_4"/>
    <origin xyz="0.0203 0 0.15005" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.9198621771937625" upper="2.9670597283903604" velocity="5.340" effort="24.2"/>
  </joint>
  <link name="link_5">
    <inertial>
      <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
      <mass value="0.34"/>
      <inertia ixx="0.3e-3" iyy="0.4e-3" izz="0.3e-3" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/>
    <child link="link_5"/>
    <origin xyz="0 0 0.4318" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.7453292519943295" upper="1.7453292519943295" velocity="5.089" effort="20.1"/>
  </joint>
  <link name="link_6">
    <inertial>
      <origin xyz="0 0 0.032" rpy="0 0 0"/>
      <mass value="0.09"/>
      <inertia ixx="0.15e-3" iyy="0.15e-3" izz="0.04e-3" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/>
    <child link="link_6"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-4.642575810304916" upper="4.642575810304916" velocity="5.738" effort="21.3"/>
  </joint>
  <link name="tool0"/>
  <joint name="tool0_joint" type="fixed">
    <parent link="link_6"/>
    <child link="tool0"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
</robot>
