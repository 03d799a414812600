<?xml version="1.0"?>
<!-- The paper's robot (section 3.1) as a URDF: the five positioning stages (x, y, z, yaw,
     pitch), the LASF16 feed, the force sensor on the needle hub and the needle tip. Limits are
     rigs/paper-robot.toml's in SI (m, rad, m/s, rad/s); a test (vena-control,
     tests/it/urdf.rs) checks the chain, the limits and the needle's direction against it (and
     vena-control's urdf module reads it for /tf and the MCAP's frames). Joint names are the ones the
     ROS 2 stage controller is driven by. Geometry: boxes and a cylinder, for a 3-D view only.
     The needle runs along the feed's +x; the sensor frame has z along the needle, as vena's
     wrench (vena_hal::Wrench). Lengths the paper does not give (the needle's 40 mm past the
     hub, the links' sizes) are assumed. -->
<robot name="paper-robot">
  <link name="base_link">
    <visual><geometry><box size="0.12 0.12 0.01"/></geometry></visual>
  </link>
  <link name="x_carriage">
    <visual><geometry><box size="0.03 0.1 0.01"/></geometry></visual>
  </link>
  <link name="y_carriage">
    <visual><geometry><box size="0.03 0.03 0.01"/></geometry></visual>
  </link>
  <link name="z_carriage">
    <visual><geometry><box size="0.02 0.02 0.05"/></geometry></visual>
  </link>
  <link name="yaw_link">
    <visual><geometry><cylinder radius="0.012" length="0.01"/></geometry></visual>
  </link>
  <link name="end_effector">
    <visual><geometry><box size="0.05 0.02 0.02"/></geometry></visual>
  </link>
  <link name="feed_carriage">
    <visual><geometry><box size="0.02 0.015 0.015"/></geometry></visual>
  </link>
  <link name="ft_sensor"/>
  <link name="needle_tip"/>

  <joint name="stage_x" type="prismatic">
    <parent link="base_link"/>
    <child link="x_carriage"/>
    <origin xyz="0 0 0.01" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0.07" velocity="0.02" effort="50"/>
  </joint>
  <joint name="stage_y" type="prismatic">
    <parent link="x_carriage"/>
    <child link="y_carriage"/>
    <origin xyz="0 0 0.01" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.08" velocity="0.02" effort="50"/>
  </joint>
  <joint name="stage_z" type="prismatic">
    <parent link="y_carriage"/>
    <child link="z_carriage"/>
    <origin xyz="0 0 0.01" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="0" upper="0.04" velocity="0.01" effort="50"/>
  </joint>
  <joint name="stage_yaw" type="revolute">
    <parent link="z_carriage"/>
    <child link="yaw_link"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.785398" upper="0.785398" velocity="0.523599" effort="5"/>
  </joint>
  <!-- Pitch tips the needle down towards the skin: about +y (right-handed, +x turns towards
       -z), so positive is down, as vena's needle direction u = (cos p cos y, cos p sin y,
       -sin p) (docs/DESIGN.md, "Units and frames"). -->
  <joint name="stage_pitch" type="revolute">
    <parent link="yaw_link"/>
    <child link="end_effector"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.523599" velocity="0.523599" effort="5"/>
  </joint>
  <joint name="feed" type="prismatic">
    <parent link="end_effector"/>
    <child link="feed_carriage"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0.016" velocity="0.03" effort="10"/>
  </joint>
  <!-- The sensor on the needle hub: its z along the needle (+x of the feed). -->
  <joint name="ft_sensor_mount" type="fixed">
    <parent link="feed_carriage"/>
    <child link="ft_sensor"/>
    <origin xyz="0.01 0 0" rpy="0 1.570796 0"/>
  </joint>
  <joint name="needle" type="fixed">
    <parent link="feed_carriage"/>
    <child link="needle_tip"/>
    <origin xyz="0.05 0 0" rpy="0 0 0"/>
  </joint>
</robot>
