<?xml version="1.0"?>
<!-- three_finger: written by `tripfinger hand export --urdf` from its hand file. Fingertip radii, stiffness, gains and faces are the hand file's, not URDF's. -->
<robot name="three_finger">
  <link name="world"/>
  <joint name="index_root" type="fixed">
    <parent link="world"/><child link="index_base"/>
    <origin xyz="0.0148 0.0188 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="index_base"/>
  <joint name="index_x1_1" type="revolute">
    <parent link="index_base"/><child link="index_link1"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="1000" velocity="1000"/>
  </joint>
  <link name="index_link1">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="0.0"/>
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0"/>
    </inertial>
  </link>
  <joint name="index_y1_2" type="revolute">
    <parent link="index_link1"/><child link="index_link2"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="1000" velocity="1000"/>
  </joint>
  <link name="index_link2">
    <inertial>
      <origin xyz="0.025 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="0.05"/>
      <inertia ixx="6e-07" ixy="0.0" ixz="0.0" iyy="1.04e-05" iyz="0.0" izz="1.04e-05"/>
    </inertial>
  </link>
  <joint name="index_y2" type="revolute">
    <parent link="index_link2"/><child link="index_link3"/>
    <origin xyz="0.05 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="1000" velocity="1000"/>
  </joint>
  <link name="index_link3">
    <inertial>
      <origin xyz="0.015 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="0.03"/>
      <inertia ixx="3.8e-07" ixy="0.0" ixz="0.0" iyy="2.25e-06" iyz="0.0" izz="2.25e-06"/>
    </inertial>
  </link>
  <joint name="index_y3" type="revolute">
    <parent link="index_link3"/><child link="index_link4"/>
    <origin xyz="0.03 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="1000" velocity="1000"/>
  </joint>
  <link name="index_link4">
    <inertial>
      <origin xyz="0.01 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="0.02"/>
      <inertia ixx="2.5e-07" ixy="0.0" ixz="0.0" iyy="6.7e-07" iyz="0.0" izz="6.7e-07"/>
    </inertial>
  </link>
  <joint name="index_tip_joint" type="fixed">
    <parent link="index_link4"/><child link="index_tip"/>
    <origin xyz="0.02 0.0 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="index_tip"/>
  <joint name="middle_root" type="fixed">
    <parent link="world"/><child link="middle_base"/>
    <origin xyz="0.0 0.0376 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="middle_base"/>
  <joint name="middle_y1_1" type="revolute">
    <parent link="middle_base"/><child link="middle_link1"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="1000" velocity="1000"/>
  </joint>
  <link name="middle_link1">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="0.0"/>
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0"/>
    </inertial>
  </link>
  <joint name="middle_x1_2" type="revolute">
    <parent link="middle_link1"/><child link="middle_link2"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="1000" velocity="1000"/>
  </joint>
  <link name="middle_link2">
    <inertial>
      <origin xyz="0.0 0.025 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="0.05"/>
      <inertia ixx="1.04e-05" ixy="0.0" ixz="0.0" iyy="6e-07" iyz="0.0" izz="1.04e-05"/>
    </inertial>
  </link>
  <joint name="middle_x2" type="revolute">
    <parent link="middle_link2"/><child link="middle_link3"/>
    <origin xyz="0.0 0.05 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="1000" velocity="1000"/>
  </joint>
  <link name="middle_link3">
    <inertial>
      <origin xyz="0.0 0.015 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="0.03"/>
      <inertia ixx="2.25e-06" ixy="0.0" ixz="0.0" iyy="3.8e-07" iyz="0.0" izz="2.25e-06"/>
    </inertial>
  </link>
  <joint name="middle_x3" type="revolute">
    <parent link="middle_link3"/><child link="middle_link4"/>
    <origin xyz="0.0 0.03 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="1000" velocity="1000"/>
  </joint>
  <link name="middle_link4">
    <inertial>
      <origin xyz="0.0 0.01 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="0.02"/>
      <inertia ixx="6.7e-07" ixy="0.0" ixz="0.0" iyy="2.5e-07" iyz="0.0" izz="6.7e-07"/>
    </inertial>
  </link>
  <joint name="middle_tip_joint" type="fixed">
    <parent link="middle_link4"/><child link="middle_tip"/>
    <origin xyz="0.0 0.02 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="middle_tip"/>
  <joint name="thumb_root" type="fixed">
    <parent link="world"/><child link="thumb_base"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="thumb_base"/>
  <joint name="thumb_z1_1" type="revolute">
    <parent link="thumb_base"/><child link="thumb_link1"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1.0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="1000" velocity="1000"/>
  </joint>
  <link name="thumb_link1">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="0.0"/>
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0"/>
    </inertial>
  </link>
  <joint name="thumb_y1_2" type="revolute">
    <parent link="thumb_link1"/><child link="thumb_link2"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1.0 0.0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="1000" velocity="1000"/>
  </joint>
  <link name="thumb_link2">
    <inertial>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="0.0"/>
      <inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0"/>
    </inertial>
  </link>
  <joint name="thumb_x1_3" type="revolute">
    <parent link="thumb_link2"/><child link="thumb_link3"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="1000" velocity="1000"/>
  </joint>
  <link name="thumb_link3">
    <inertial>
      <origin xyz="0.0 0.025 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="0.05"/>
      <inertia ixx="1.04e-05" ixy="0.0" ixz="0.0" iyy="6e-07" iyz="0.0" izz="1.04e-05"/>
    </inertial>
  </link>
  <joint name="thumb_x2" type="revolute">
    <parent link="thumb_link3"/><child link="thumb_link4"/>
    <origin xyz="0.0 0.05 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="1000" velocity="1000"/>
  </joint>
  <link name="thumb_link4">
    <inertial>
      <origin xyz="0.0 0.015 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="0.03"/>
      <inertia ixx="2.25e-06" ixy="0.0" ixz="0.0" iyy="3.8e-07" iyz="0.0" izz="2.25e-06"/>
    </inertial>
  </link>
  <joint name="thumb_x3" type="revolute">
    <parent link="thumb_link4"/><child link="thumb_link5"/>
    <origin xyz="0.0 0.03 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="1.0 0.0 0.0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="1000" velocity="1000"/>
  </joint>
  <link name="thumb_link5">
    <inertial>
      <origin xyz="0.0 0.01 0.0" rpy="0.0 0.0 0.0"/>
      <mass value="0.02"/>
      <inertia ixx="6.7e-07" ixy="0.0" ixz="0.0" iyy="2.5e-07" iyz="0.0" izz="6.7e-07"/>
    </inertial>
  </link>
  <joint name="thumb_tip_joint" type="fixed">
    <parent link="thumb_link5"/><child link="thumb_tip"/>
    <origin xyz="0.0 0.02 0.0" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="thumb_tip"/>
</robot>
