<?xml version="1.0"?>
<!-- Trossen Robotics / Interbotix PincherX 150 (px150): the kinematic chain to the gripper point and the links'
     masses and centres of mass, transcribed (numbers only: no meshes, no transmissions, no finger joints) from
     Interbotix's interbotix_ros_manipulators, interbotix_xsarm_descriptions/urdf/px150.urdf.xacro (BSD-3-Clause).
     Left out: the gripper prop (0.00434 kg) and the two fingers (0.016246 kg each, on prismatic joints). -->
<robot name="px150">
  <link name="base_link">
    <inertial><origin xyz="-0.0354561 -0.0033567 0.0253423"/><mass value="0.766173"/>
      <inertia ixx="0.003355" iyy="0.001357" izz="0.004112" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="waist" type="revolute">
    <axis xyz="0 0 1"/><limit effort="8" lower="-3.141582653589793" upper="3.141582653589793" velocity="3.14159"/>
    <origin rpy="0 0 0" xyz="0 0 0.06566"/><parent link="base_link"/><child link="shoulder_link"/>
  </joint>
  <link name="shoulder_link">
    <inertial><origin xyz="-0.000100075 0.0000203624 0.0104104"/><mass value="0.287601"/>
      <inertia ixx="0.000239" iyy="0.0003634" izz="0.0004126" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="shoulder" type="revolute">
    <axis xyz="0 1 0"/><limit effort="18" lower="-1.9722220547535925" upper="1.9373154697137058" velocity="3.14159"/>
    <origin rpy="0 0 0" xyz="0 0 0.03891"/><parent link="shoulder_link"/><child link="upper_arm_link"/>
  </joint>
  <link name="upper_arm_link">
    <inertial><origin xyz="0.0166098 0.0000000279 0.115735"/><mass value="0.338081"/>
      <inertia ixx="0.001021" iyy="0.001132" izz="0.0003525" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="elbow" type="revolute">
    <axis xyz="0 1 0"/><limit effort="13" lower="-2.0943951023931953" upper="1.6580627893946132" velocity="3.14159"/>
    <origin rpy="0 0 0" xyz="0.05 0 0.15"/><parent link="upper_arm_link"/><child link="forearm_link"/>
  </joint>
  <link name="forearm_link">
    <inertial><origin xyz="0.084847 -0.0001072261 0"/><mass value="0.226542"/>
      <inertia ixx="0.0005125" iyy="0.00004988" izz="0.0005207" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="wrist_angle" type="revolute">
    <axis xyz="0 1 0"/><limit effort="5" lower="-1.7453292519943295" upper="2.1467549799530254" velocity="3.14159"/>
    <origin rpy="0 0 0" xyz="0.15 0 0"/><parent link="forearm_link"/><child link="wrist_link"/>
  </joint>
  <link name="wrist_link">
    <inertial><origin xyz="0.04236 -0.000010411 0.010577"/><mass value="0.084957"/>
      <inertia ixx="0.00003082" iyy="0.00002822" izz="0.00003152" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="wrist_rotate" type="revolute">
    <axis xyz="1 0 0"/><limit effort="1" lower="-3.141582653589793" upper="3.141582653589793" velocity="3.14159"/>
    <origin rpy="0 0 0" xyz="0.065 0 0"/><parent link="wrist_link"/><child link="gripper_link"/>
  </joint>
  <link name="gripper_link">
    <inertial><origin xyz="0.02163 0 0.01141"/><mass value="0.072885"/>
      <inertia ixx="0.00002537" iyy="0.00001836" izz="0.00001674" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="ee_arm" type="fixed">
    <origin rpy="0 0 0" xyz="0.043 0 0"/><parent link="gripper_link"/><child link="ee_arm_link"/>
  </joint>
  <link name="ee_arm_link">
    <inertial><origin xyz="0 0 0"/><mass value="0.001"/>
      <inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="gripper_bar" type="fixed">
    <origin rpy="0 0 0" xyz="0 0 0"/><parent link="ee_arm_link"/><child link="gripper_bar_link"/>
  </joint>
  <link name="gripper_bar_link">
    <inertial><origin xyz="0.009687 0.000000566 0.004962"/><mass value="0.034199"/>
      <inertia ixx="0.0000074125" iyy="0.00002843" izz="0.0000286" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="ee_bar" type="fixed">
    <origin rpy="0 0 0" xyz="0.023 0 0"/><parent link="gripper_bar_link"/><child link="fingers_link"/>
  </joint>
  <link name="fingers_link">
    <inertial><origin xyz="0 0 0"/><mass value="0.001"/>
      <inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="ee_gripper" type="fixed">
    <origin rpy="0 0 0" xyz="0.027575 0 0"/><parent link="fingers_link"/><child link="ee_gripper_link"/>
  </joint>
  <link name="ee_gripper_link">
    <inertial><origin xyz="0 0 0"/><mass value="0.001"/>
      <inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
</robot>
