<?xml version="1.0"?>
<robot name="ur5e_mir100_tool150">
  <link name="base_footprint">
    <inertial><mass value="58"/><origin xyz="0.037645999999999999 0 0.17599999999999999" rpy="0 0 0"/><inertia ixx="2.2248026666666663" ixy="0" ixz="0" iyy="4.4273526666666667" iyz="0" izz="5.4544166666666669"/></inertial>
    <visual><origin xyz="0.037645999999999999 0 0.17599999999999999" rpy="0 0 0"/><geometry><box size="0.89000000000000001 0.57999999999999996 0.35199999999999998"/></geometry><material name="mir_white"><color rgba="0.92 0.92 0.9 1"/></material></visual>
    <collision name="mir_body"><origin xyz="0.037645999999999999 0 0.17599999999999999" rpy="0 0 0"/><geometry><box size="0.89000000000000001 0.57999999999999996 0.35199999999999998"/></geometry></collision>
    <visual><origin xyz="-0.26235000000000003 0.10000000000000001 0.59699999999999998" rpy="0 0 0"/><geometry><box size="0.29000799999999993 0.29000799999999993 0.48999999999999999"/></geometry><material name="mir_white"><color rgba="0.92 0.92 0.9 1"/></material></visual>
    <collision name="top_module"><origin xyz="-0.26235000000000003 0.10000000000000001 0.59699999999999998" rpy="0 0 0"/><geometry><box size="0.29000799999999993 0.29000799999999993 0.48999999999999999"/></geometry></collision>
  </link>
  <link name="base_link">
    <inertial><mass value="0.1"/><origin xyz="0 0 0" rpy="0 0 0"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
    <visual><origin xyz="0 0 0.042999999999999997" rpy="0 0 0"/><geometry><cylinder radius="0.075999999999999998" length="0.085999999999999993"/></geometry><material name="ur_grey"><color rgba="0.7 0.7 0.72 1"/></material></visual>
    <collision name="arm_base"><origin xyz="0 0 0.042999999999999997" rpy="0 0 0"/><geometry><cylinder radius="0.075999999999999998" length="0.085999999999999993"/></geometry></collision>
  </link>
  <joint name="arm_mount" type="fixed">
    <origin xyz="-0.26235000000000003 0.10000000000000001 0.84199999999999997" rpy="0 0 3.1415926535897931"/>
    <parent link="base_footprint"/><child link="base_link"/>
  </joint>
  <link name="shoulder_link">
    <inertial><mass value="3.7610000000000001"/><origin xyz="0 -0.0019300000000000001 0.13689000000000001" rpy="1.5707963267948966 0 0"/><inertia ixx="0.0070020999999999998" ixy="7.3e-07" ixz="-1.0530000000000001e-05" iyy="0.0064809100000000003" iyz="0.00049994000000000004" izz="0.0065728599999999998"/></inertial>
    <visual><origin xyz="0 0 0.12675" rpy="0 0 0"/><geometry><cylinder radius="0.065000000000000002" length="0.071500000000000008"/></geometry><material name="ur_grey"><color rgba="0.7 0.7 0.72 1"/></material></visual>
    <collision name="shoulder_link_0"><origin xyz="0 0 0.12675" rpy="0 0 0"/><geometry><cylinder radius="0.065000000000000002" length="0.071500000000000008"/></geometry></collision>
    <visual><origin xyz="0 -0.0015000000000000013 0.16250000000000001" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.065000000000000002" length="0.13300000000000001"/></geometry><material name="ur_grey"><color rgba="0.7 0.7 0.72 1"/></material></visual>
    <collision name="shoulder_link_1"><origin xyz="0 -0.0015000000000000013 0.16250000000000001" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.065000000000000002" length="0.13300000000000001"/></geometry></collision>
  </link>
  <joint name="shoulder_pan_joint" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <parent link="base_link"/><child link="shoulder_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853071795862" upper="6.2831853071795862" effort="150" velocity="3.1415926535897931"/>
  </joint>
  <link name="upper_arm_link">
    <inertial><mass value="8.0579999999999998"/><origin xyz="-0.21249999999999999 0 0.11336" rpy="0 0 0"/><inertia ixx="0.01505885" ixy="-5.3999999999999998e-05" ixz="5.6300000000000003e-06" iyy="0.33388086" iyz="-1.81e-06" izz="0.33247207000000001"/></inertial>
    <visual><origin xyz="0 0 0.13800000000000001" rpy="0 0 0"/><geometry><cylinder radius="0.065000000000000002" length="0.13"/></geometry><material name="ur_grey"><color rgba="0.7 0.7 0.72 1"/></material></visual>
    <collision name="upper_arm_link_0"><origin xyz="0 0 0.13800000000000001" rpy="0 0 0"/><geometry><cylinder radius="0.065000000000000002" length="0.13"/></geometry></collision>
    <visual><origin xyz="-0.21249999999999999 0 0.13800000000000001" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.055" length="0.42499999999999999"/></geometry><material name="ur_grey"><color rgba="0.7 0.7 0.72 1"/></material></visual>
    <collision name="upper_arm_link_1"><origin xyz="-0.21249999999999999 0 0.13800000000000001" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.055" length="0.42499999999999999"/></geometry></collision>
    <visual><origin xyz="-0.42499999999999999 0 0.13800000000000001" rpy="0 0 0"/><geometry><cylinder radius="0.065000000000000002" length="0.13"/></geometry><material name="ur_grey"><color rgba="0.7 0.7 0.72 1"/></material></visual>
    <collision name="upper_arm_link_2"><origin xyz="-0.42499999999999999 0 0.13800000000000001" rpy="0 0 0"/><geometry><cylinder radius="0.065000000000000002" length="0.13"/></geometry></collision>
  </link>
  <joint name="shoulder_lift_joint" type="revolute">
    <origin xyz="0 0 0.16250000000000001" rpy="1.5707963267948966 0 0"/>
    <parent link="shoulder_link"/><child link="upper_arm_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853071795862" upper="6.2831853071795862" effort="150" velocity="3.1415926535897931"/>
  </joint>
  <link name="forearm_link">
    <inertial><mass value="2.8460000000000001"/><origin xyz="-0.2422 0 0.026499999999999999" rpy="0 0 0"/><inertia ixx="0.0039963200000000003" ixy="-1.365e-05" ixz="0.00137272" iyy="0.078792539999999994" iyz="-6.6000000000000003e-06" izz="0.078485100000000002"/></inertial>
    <visual><origin xyz="0 0 0.005000000000000001" rpy="0 0 0"/><geometry><cylinder radius="0.065000000000000002" length="0.126"/></geometry><material name="ur_grey"><color rgba="0.7 0.7 0.72 1"/></material></visual>
    <collision name="forearm_link_0"><origin xyz="0 0 0.005000000000000001" rpy="0 0 0"/><geometry><cylinder radius="0.065000000000000002" length="0.126"/></geometry></collision>
    <visual><origin xyz="-0.1961 0 0.0070000000000000001" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.044999999999999998" length="0.39219999999999999"/></geometry><material name="ur_grey"><color rgba="0.7 0.7 0.72 1"/></material></visual>
    <collision name="forearm_link_1"><origin xyz="-0.1961 0 0.0070000000000000001" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.044999999999999998" length="0.39219999999999999"/></geometry></collision>
    <visual><origin xyz="-0.39219999999999999 0 0.0069999999999999993" rpy="0 0 0"/><geometry><cylinder radius="0.047500000000000001" length="0.095000000000000001"/></geometry><material name="ur_grey"><color rgba="0.7 0.7 0.72 1"/></material></visual>
    <collision name="forearm_link_2"><origin xyz="-0.39219999999999999 0 0.0069999999999999993" rpy="0 0 0"/><geometry><cylinder radius="0.047500000000000001" length="0.095000000000000001"/></geometry></collision>
  </link>
  <joint name="elbow_joint" type="revolute">
    <origin xyz="-0.42499999999999999 0 0" rpy="0 0 0"/>
    <parent link="upper_arm_link"/><child link="forearm_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853071795862" upper="6.2831853071795862" effort="150" velocity="3.1415926535897931"/>
  </joint>
  <link name="wrist_1_link">
    <inertial><mass value="1.3700000000000001"/><origin xyz="0 -0.01634 0.13150000000000001" rpy="1.5707963267948966 0 0"/><inertia ixx="0.0016549100000000001" ixy="-2.8200000000000001e-06" ixz="-4.3800000000000004e-06" iyy="0.00135962" iyz="0.00010157000000000001" izz="0.00126279"/></inertial>
    <visual><origin xyz="0 0 0.0964" rpy="0 0 0"/><geometry><cylinder radius="0.047500000000000001" length="0.073800000000000004"/></geometry><material name="ur_grey"><color rgba="0.7 0.7 0.72 1"/></material></visual>
    <collision name="wrist_1_link_0"><origin xyz="0 0 0.0964" rpy="0 0 0"/><geometry><cylinder radius="0.047500000000000001" length="0.073800000000000004"/></geometry></collision>
    <visual><origin xyz="0 0.010000000000000002 0.1333" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.047500000000000001" length="0.115"/></geometry><material name="ur_grey"><color rgba="0.7 0.7 0.72 1"/></material></visual>
    <collision name="wrist_1_link_1"><origin xyz="0 0.010000000000000002 0.1333" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.047500000000000001" length="0.115"/></geometry></collision>
  </link>
  <joint name="wrist_1_joint" type="revolute">
    <origin xyz="-0.39219999999999999 0 0" rpy="0 0 0"/>
    <parent link="forearm_link"/><child link="wrist_1_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853071795862" upper="6.2831853071795862" effort="150" velocity="3.1415926535897931"/>
  </joint>
  <link name="wrist_2_link">
    <inertial><mass value="1.3"/><origin xyz="0 0.01634 0.097900000000000001" rpy="-1.5707963267948966 0 0"/><inertia ixx="0.0013561700000000001" ixy="-2.74e-06" ixz="4.4399999999999998e-06" iyy="0.00127827" iyz="-5.0479999999999998e-05" izz="0.00096613999999999999"/></inertial>
    <visual><origin xyz="0 0 0.076100000000000001" rpy="0 0 0"/><geometry><cylinder radius="0.047500000000000001" length="0.047199999999999999"/></geometry><material name="ur_grey"><color rgba="0.7 0.7 0.72 1"/></material></visual>
    <collision name="wrist_2_link_0"><origin xyz="0 0 0.076100000000000001" rpy="0 0 0"/><geometry><cylinder radius="0.047500000000000001" length="0.047199999999999999"/></geometry></collision>
    <visual><origin xyz="0 -0.0024999999999999988 0.099699999999999997" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.047500000000000001" length="0.10000000000000001"/></geometry><material name="ur_grey"><color rgba="0.7 0.7 0.72 1"/></material></visual>
    <collision name="wrist_2_link_1"><origin xyz="0 -0.0024999999999999988 0.099699999999999997" rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.047500000000000001" length="0.10000000000000001"/></geometry></collision>
  </link>
  <joint name="wrist_2_joint" type="revolute">
    <origin xyz="0 0 0.1333" rpy="1.5707963267948966 0 0"/>
    <parent link="wrist_1_link"/><child link="wrist_2_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853071795862" upper="6.2831853071795862" effort="150" velocity="3.1415926535897931"/>
  </joint>
  <link name="wrist_3_link">
    <inertial><mass value="0.36499999999999999"/><origin xyz="0 0 0.098441000000000001" rpy="0 0 0"/><inertia ixx="0.00018694" ixy="5.9999999999999995e-08" ixz="-1.6999999999999999e-07" iyy="0.00018908" iyz="-9.1999999999999998e-07" izz="0.00025755999999999999"/></inertial>
    <visual><origin xyz="0 0 0.076049999999999993" rpy="0 0 0"/><geometry><cylinder radius="0.044999999999999998" length="0.047099999999999996"/></geometry><material name="ur_grey"><color rgba="0.7 0.7 0.72 1"/></material></visual>
    <collision name="wrist_3_link_0"><origin xyz="0 0 0.076049999999999993" rpy="0 0 0"/><geometry><cylinder radius="0.044999999999999998" length="0.047099999999999996"/></geometry></collision>
  </link>
  <joint name="wrist_3_joint" type="revolute">
    <origin xyz="0 0 0.099699999999999997" rpy="-1.5707963267948966 0 0"/>
    <parent link="wrist_2_link"/><child link="wrist_3_link"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.2831853071795862" upper="6.2831853071795862" effort="150" velocity="3.1415926535897931"/>
  </joint>
  <link name="tool0">
    <inertial><mass value="0.1"/><origin xyz="0 0 0" rpy="0 0 0"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
    <visual><origin xyz="0 0 0.074999999999999997" rpy="0 0 0"/><geometry><cylinder radius="0.025000000000000001" length="0.14999999999999999"/></geometry><material name="tool_orange"><color rgba="0.95 0.55 0.1 1"/></material></visual>
    <collision name="tool"><origin xyz="0 0 0.074999999999999997" rpy="0 0 0"/><geometry><cylinder radius="0.025000000000000001" length="0.14999999999999999"/></geometry></collision>
  </link>
  <joint name="wrist_3_link-tool0_fixed_joint" type="fixed">
    <origin xyz="0 0 0.099599999999999994" rpy="0 0 0"/>
    <parent link="wrist_3_link"/><child link="tool0"/>
  </joint>
  <link name="tool_tip">
    <inertial><mass value="0.1"/><origin xyz="0 0 0" rpy="0 0 0"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
  </link>
  <joint name="tool0-tool_tip" type="fixed">
    <origin xyz="0 0 0.14999999999999999" rpy="0 0 0"/>
    <parent link="tool0"/><child link="tool_tip"/>
  </joint>
</robot>
