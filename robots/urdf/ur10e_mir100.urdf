<?xml version="1.0"?>
<robot name="ur10e_mir100">
  <link name="base_footprint">
    <inertial><mass value="58"/><origin xyz="0.037645999999999999 0 0.17599999999999999" rpy="0 0 0"/><inertia ixx="2.2248026666666663" ixy="0" ixz="0" iyy="4.4273526666666667" iyz="0" izz="5.4544166666666669"/></inertial>
    <visual><origin xyz="0.037645999999999999 0 0.17599999999999999" rpy="0 0 0"/><geometry><box size="0.89000000000000001 0.57999999999999996 0.35199999999999998"/></geometry><material name="mir_white"><color rgba="0.92 0.92 0.9 1"/></material></visual>
    <collision name="mir_body"><origin xyz="0.037645999999999999 0 0.17599999999999999" rpy="0 0 0"/><geometry><box size="0.89000000000000001 0.57999999999999996 0.35199999999999998"/></geometry></collision>
    <visual><origin xyz="-0.26235000000000003 0.10000000000000001 0.59699999999999998" rpy="0 0 0"/><geometry><box size="0.29000799999999993 0.29000799999999993 0.48999999999999999"/></geometry><material name="mir_white"><color rgba="0.92 0.92 0.9 1"/></material></visual>
    <collision name="top_module"><origin xyz="-0.26235000000000003 0.10000000000000001 0.59699999999999998" rpy="0 0 0"/><geometry><box size="0.29000799999999993 0.29000799999999993 0.48999999999999999"/></geometry></collision>
  </link>
  <link name="base_link">
    <inertial><mass value="0.1"/><origin xyz="0 0 0" rpy="0 0 0"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
    <visual><origin xyz="0 0 0.044999999999999998" rpy="0 0 0"/><geometry><cylinder radius="0.095000000000000001" length="0.089999999999999997"/></geometry><material name="ur_grey"><color rgba="0.7 0.7 0.72 1"/></material></visual>
    <collision name="arm_base"><origin xyz="0 0 0.044999999999999998" rpy="0 0 0"/><geometry><cylinder radius="0.095000000000000001" length="0.089999999999999997"/></geometry></collision>
  </link>
  <joint name="arm_mount" type="fixed">
    <origin xyz="-0.26235000000000003 0.10000000000000001 0.84199999999999997" rpy="0 0 3.1415926535897931"/>
    <parent link="base_footprint"/><child link="base_link"/>
  </joint>
  <link name="shoulder_link">
    <inertial><mass value="7.3689999999999998"/><origin xyz="0.021000000000000001 -0.027 0.1807" rpy="1.5707963267948966 0 0"/><inertia ixx="0.034079999999999999" ixy="2.0000000000000002e-05" ixz="-0.0042500000000000003" iyy="0.035290000000000002" iyz="8.0000000000000007e-05" izz="0.021559999999999999"/></inertial>
    <visual><origin xyz="0 0 0.13785" rpy="0 0 0"/><geometry><cylinder radius="0.080000000000000002" length="0.085699999999999998"/></geometry><material name="ur_grey"><color rgba="0.7 0.7 0.72 1"/></material></visual>
    <collision name="shoulder_link_0"><origin xyz="0 0 0.13785" rpy="0 0 0"/><geometry><cylinder radius="0.080000000000000002" length="0.085699999999999998"/></geometry></collision>
    <visual><origin xyz="0 -0.0055999999999999939 0.1807" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.080000000000000002" length="0.17119999999999999"/></geometry><material name="ur_grey"><color rgba="0.7 0.7 0.72 1"/></material></visual>
    <collision name="shoulder_link_1"><origin xyz="0 -0.0055999999999999939 0.1807" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.080000000000000002" length="0.17119999999999999"/></geometry></collision>
  </link>
  <joint name="shoulder_pan_joint" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="base_link"/><child link="shoulder_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853071795862" upper="6.2831853071795862" effort="150" velocity="3.1415926535897931"/>
  </joint>
  <link name="upper_arm_link">
    <inertial><mass value="13.051"/><origin xyz="-0.23269999999999999 0 0.158" rpy="0 0 0"/><inertia ixx="0.028139999999999998" ixy="5.0000000000000002e-05" ixz="-0.015610000000000001" iyy="0.77068000000000003" iyz="2.0000000000000002e-05" izz="0.76942999999999995"/></inertial>
    <visual><origin xyz="0 0 0.1762" rpy="0 0 0"/><geometry><cylinder radius="0.080000000000000002" length="0.15999999999999998"/></geometry><material name="ur_grey"><color rgba="0.7 0.7 0.72 1"/></material></visual>
    <collision name="upper_arm_link_0"><origin xyz="0 0 0.1762" rpy="0 0 0"/><geometry><cylinder radius="0.080000000000000002" length="0.15999999999999998"/></geometry></collision>
    <visual><origin xyz="-0.30635000000000001 0 0.1762" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.065000000000000002" length="0.61270000000000002"/></geometry><material name="ur_grey"><color rgba="0.7 0.7 0.72 1"/></material></visual>
    <collision name="upper_arm_link_1"><origin xyz="-0.30635000000000001 0 0.1762" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.065000000000000002" length="0.61270000000000002"/></geometry></collision>
    <visual><origin xyz="-0.61270000000000002 0 0.1762" rpy="0 0 0"/><geometry><cylinder radius="0.070000000000000007" length="0.14000000000000001"/></geometry><material name="ur_grey"><color rgba="0.7 0.7 0.72 1"/></material></visual>
    <collision name="upper_arm_link_2"><origin xyz="-0.61270000000000002 0 0.1762" rpy="0 0 0"/><geometry><cylinder radius="0.070000000000000007" length="0.14000000000000001"/></geometry></collision>
  </link>
  <joint name="shoulder_lift_joint" type="revolute">
    <origin xyz="0 0 0.1807" rpy="1.5707963267948966 0 0"/>
    <parent link="shoulder_link"/><child link="upper_arm_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853071795862" upper="6.2831853071795862" effort="150" velocity="3.1415926535897931"/>
  </joint>
  <link name="forearm_link">
    <inertial><mass value="3.9889999999999999"/><origin xyz="-0.33155000000000001 0 0.068000000000000005" rpy="0 0 0"/><inertia ixx="0.01014" ixy="8.0000000000000007e-05" ixz="0.0091599999999999997" iyy="0.30928" iyz="0" izz="0.30646000000000001"/></inertial>
    <visual><origin xyz="0 0 0.03524999999999999" rpy="0 0 0"/><geometry><cylinder radius="0.070000000000000007" length="0.13189999999999999"/></geometry><material name="ur_grey"><color rgba="0.7 0.7 0.72 1"/></material></visual>
    <collision name="forearm_link_0"><origin xyz="0 0 0.03524999999999999" rpy="0 0 0"/><geometry><cylinder radius="0.070000000000000007" length="0.13189999999999999"/></geometry></collision>
    <visual><origin xyz="-0.285775 0 0.039300000000000002" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.050000000000000003" length="0.57155"/></geometry><material name="ur_grey"><color rgba="0.7 0.7 0.72 1"/></material></visual>
    <collision name="forearm_link_1"><origin xyz="-0.285775 0 0.039300000000000002" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.050000000000000003" length="0.57155"/></geometry></collision>
    <visual><origin xyz="-0.57155 0 0.039300000000000002" rpy="0 0 0"/><geometry><cylinder radius="0.059999999999999998" length="0.12"/></geometry><material name="ur_grey"><color rgba="0.7 0.7 0.72 1"/></material></visual>
    <collision name="forearm_link_2"><origin xyz="-0.57155 0 0.039300000000000002" rpy="0 0 0"/><geometry><cylinder radius="0.059999999999999998" length="0.12"/></geometry></collision>
  </link>
  <joint name="elbow_joint" type="revolute">
    <origin xyz="-0.61270000000000002 0 0" rpy="0 0 0"/>
    <parent link="upper_arm_link"/><child link="forearm_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853071795862" upper="6.2831853071795862" effort="150" velocity="3.1415926535897931"/>
  </joint>
  <link name="wrist_1_link">
    <inertial><mass value="2.1000000000000001"/><origin xyz="0 -0.017999999999999999 0.18115000000000001" rpy="1.5707963267948966 0 0"/><inertia ixx="0.00296" ixy="-1.0000000000000001e-05" ixz="0" iyy="0.0022200000000000002" iyz="-0.00024000000000000001" izz="0.0025799999999999998"/></inertial>
    <visual><origin xyz="0 0 0.13922499999999999" rpy="0 0 0"/><geometry><cylinder radius="0.059999999999999998" length="0.069849999999999995"/></geometry><material name="ur_grey"><color rgba="0.7 0.7 0.72 1"/></material></visual>
    <collision name="wrist_1_link_0"><origin xyz="0 0 0.13922499999999999" rpy="0 0 0"/><geometry><cylinder radius="0.059999999999999998" length="0.069849999999999995"/></geometry></collision>
    <visual><origin xyz="0 0.010000000000000002 0.17415" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.059999999999999998" length="0.14000000000000001"/></geometry><material name="ur_grey"><color rgba="0.7 0.7 0.72 1"/></material></visual>
    <collision name="wrist_1_link_1"><origin xyz="0 0.010000000000000002 0.17415" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.059999999999999998" length="0.14000000000000001"/></geometry></collision>
  </link>
  <joint name="wrist_1_joint" type="revolute">
    <origin xyz="-0.57155 0 0" rpy="0 0 0"/>
    <parent link="forearm_link"/><child link="wrist_1_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853071795862" upper="6.2831853071795862" effort="150" velocity="3.1415926535897931"/>
  </joint>
  <link name="wrist_2_link">
    <inertial><mass value="1.98"/><origin xyz="0 0.017999999999999999 0.11284999999999999" rpy="-1.5707963267948966 0 0"/><inertia ixx="0.00296" ixy="-1.0000000000000001e-05" ixz="0" iyy="0.0022200000000000002" iyz="-0.00024000000000000001" izz="0.0025799999999999998"/></inertial>
    <visual><origin xyz="0 0 0.092425000000000007" rpy="0 0 0"/><geometry><cylinder radius="0.059999999999999998" length="0.054849999999999996"/></geometry><material name="ur_grey"><color rgba="0.7 0.7 0.72 1"/></material></visual>
    <collision name="wrist_2_link_0"><origin xyz="0 0 0.092425000000000007" rpy="0 0 0"/><geometry><cylinder radius="0.059999999999999998" length="0.054849999999999996"/></geometry></collision>
    <visual><origin xyz="0 -0.0025000000000000022 0.11985" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.059999999999999998" length="0.125"/></geometry><material name="ur_grey"><color rgba="0.7 0.7 0.72 1"/></material></visual>
    <collision name="wrist_2_link_1"><origin xyz="0 -0.0025000000000000022 0.11985" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.059999999999999998" length="0.125"/></geometry></collision>
  </link>
  <joint name="wrist_2_joint" type="revolute">
    <origin xyz="0 0 0.17415" rpy="1.5707963267948966 0 0"/>
    <parent link="wrist_1_link"/><child link="wrist_2_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853071795862" upper="6.2831853071795862" effort="150" velocity="3.1415926535897931"/>
  </joint>
  <link name="wrist_3_link">
    <inertial><mass value="0.61499999999999999"/><origin xyz="0 0 0.090550000000000005" rpy="0 0 0"/><inertia ixx="0.00040000000000000002" ixy="0" ixz="0" iyy="0.00040999999999999999" iyz="0" izz="0.00034000000000000002"/></inertial>
    <visual><origin xyz="0 0 0.090774999999999995" rpy="0 0 0"/><geometry><cylinder radius="0.044999999999999998" length="0.051549999999999999"/></geometry><material name="ur_grey"><color rgba="0.7 0.7 0.72 1"/></material></visual>
    <collision name="wrist_3_link_0"><origin xyz="0 0 0.090774999999999995" rpy="0 0 0"/><geometry><cylinder radius="0.044999999999999998" length="0.051549999999999999"/></geometry></collision>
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
