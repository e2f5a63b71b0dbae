<?xml version="1.0"?>
<robot name="ur10e_mir100">
  <link name="base_footprint">
    <inertial><mass value="0.1"/><origin xyz="0 0 0" rpy="0 0 0"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
  </link>
  <link name="base_link">
    <inertial><mass value="0.1"/><origin xyz="0 0 0" rpy="0 0 0"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
  </link>
  <joint name="arm_mount" type="fixed">
    <origin xyz="-0.26235000000000003 0.10000000000000001 0.84199999999999997" rpy="0 0 3.1415926535897931"/>
    <parent link="base_footprint"/><child link="base_link"/>
  </joint>
  <link name="shoulder_link">
    <inertial><mass value="0.1"/><origin xyz="0 0 0" rpy="0 0 0"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
  </link>
  <joint name="shoulder_pan_joint" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="base_link"/><child link="shoulder_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853071795862" upper="6.2831853071795862" effort="150" velocity="3.1415926535897931"/>
  </joint>
  <link name="upper_arm_link">
    <inertial><mass value="0.1"/><origin xyz="0 0 0" rpy="0 0 0"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
  </link>
  <joint name="shoulder_lift_joint" type="revolute">
    <origin xyz="0 0 0.1807" rpy="1.5707963267948966 0 0"/>
    <parent link="shoulder_link"/><child link="upper_arm_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853071795862" upper="6.2831853071795862" effort="150" velocity="3.1415926535897931"/>
  </joint>
  <link name="forearm_link">
    <inertial><mass value="0.1"/><origin xyz="0 0 0" rpy="0 0 0"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
  </link>
  <joint name="elbow_joint" type="revolute">
    <origin xyz="-0.61270000000000002 0 0" rpy="0 0 0"/>
    <parent link="upper_arm_link"/><child link="forearm_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853071795862" upper="6.2831853071795862" effort="150" velocity="3.1415926535897931"/>
  </joint>
  <link name="wrist_1_link">
    <inertial><mass value="0.1"/><origin xyz="0 0 0" rpy="0 0 0"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
  </link>
  <joint name="wrist_1_joint" type="revolute">
    <origin xyz="-0.57155 0 0" rpy="0 0 0"/>
    <parent link="forearm_link"/><child link="wrist_1_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853071795862" upper="6.2831853071795862" effort="150" velocity="3.1415926535897931"/>
  </joint>
  <link name="wrist_2_link">
    <inertial><mass value="0.1"/><origin xyz="0 0 0" rpy="0 0 0"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
  </link>
  <joint name="wrist_2_joint" type="revolute">
    <origin xyz="0 0 0.17415" rpy="1.5707963267948966 0 0"/>
    <parent link="wrist_1_link"/><child link="wrist_2_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853071795862" upper="6.2831853071795862" effort="150" velocity="3.1415926535897931"/>
  </joint>
  <link name="wrist_3_link">
    <inertial><mass value="0.1"/><origin xyz="0 0 0" rpy="0 0 0"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
  </link>
  <joint name="wrist_3_joint" type="revolute">
    <origin xyz="0 0 0.11985" rpy="-1.5707963267948966 0 0"/>
    <parent link="wrist_2_link"/><child link="wrist_3_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853071795862" upper="6.2831853071795862" effort="150" velocity="3.1415926535897931"/>
  </joint>
  <link name="tool0">
    <inertial><mass value="0.1"/><origin xyz="0 0 0" rpy="0 0 0"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
  </link>
  <joint name="wrist_3_link-tool0_fixed_joint" type="fixed">
    <origin xyz="0 0 0.11655" rpy="0 0 0"/>
    <parent link="wrist_3_link"/><child link="tool0"/>
  </joint>
</robot>
