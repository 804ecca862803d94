<mujoco model="lbcs_test">
  <compiler angle="radian"/>

  <option timestep="0.005" integrator="implicitfast" cone="elliptic" jacobian="sparse">
    <flag speculative="enable"/>
  </option>

  <asset>
    <material name="floor_mat" rgba="0.55 0.6 0.55 1"/>
    <mesh name="obstacle0_prism" vertex="2.00121 0 0 1.99157 0.0980762 0 1.96275 0.195208 0 1.91503 0.29046 0 1.84887 0.382914 0 1.76491 0.471681 0 1.66394 0.555905 0 1.54695 0.634776 0 1.41507 0.707533 0 1.26955 0.773476 0 1.11181 0.831971 0 0.943362 0.882453 0 0.765828 0.924436 0 0.580919 0.957517 0 0.390416 0.981376 0 0.196152 0.995784 0 0 1.0006 0 -0.196152 0.995784 0 -0.390416 0.981376 0 -0.580919 0.957517 0 -0.765828 0.924436 0 -0.943362 0.882453 0 -1.11181 0.831971 0 -1.26955 0.773476 0 -1.41507 0.707533 0 -1.54695 0.634776 0 -1.66394 0.555905 0 -1.76491 0.471681 0 -1.84887 0.382914 0 -1.91503 0.29046 0 -1.96275 0.195208 0 -1.99157 0.0980762 0 -2.00121 0 0 -1.99157 -0.0980762 0 -1.96275 -0.195208 0 -1.91503 -0.29046 0 -1.84887 -0.382914 0 -1.76491 -0.471681 0 -1.66394 -0.555905 0 -1.54695 -0.634776 0 -1.41507 -0.707533 0 -1.26955 -0.773476 0 -1.11181 -0.831971 0 -0.943362 -0.882453 0 -0.765828 -0.924436 0 -0.580919 -0.957517 0 -0.390416 -0.981376 0 -0.196152 -0.995784 0 0 -1.0006 0 0.196152 -0.995784 0 0.390416 -0.981376 0 0.580919 -0.957517 0 0.765828 -0.924436 0 0.943362 -0.882453 0 1.11181 -0.831971 0 1.26955 -0.773476 0 1.41507 -0.707533 0 1.54695 -0.634776 0 1.66394 -0.555905 0 1.76491 -0.471681 0 1.84887 -0.382914 0 1.91503 -0.29046 0 1.96275 -0.195208 0 1.99157 -0.0980762 0 2.00121 0 1 1.99157 0.0980762 1 1.96275 0.195208 1 1.91503 0.29046 1 1.84887 0.382914 1 1.76491 0.471681 1 1.66394 0.555905 1 1.54695 0.634776 1 1.41507 0.707533 1 1.26955 0.773476 1 1.11181 0.831971 1 0.943362 0.882453 1 0.765828 0.924436 1 0.580919 0.957517 1 0.390416 0.981376 1 0.196152 0.995784 1 0 1.0006 1 -0.196152 0.995784 1 -0.390416 0.981376 1 -0.580919 0.957517 1 -0.765828 0.924436 1 -0.943362 0.882453 1 -1.11181 0.831971 1 -1.26955 0.773476 1 -1.41507 0.707533 1 -1.54695 0.634776 1 -1.66394 0.555905 1 -1.76491 0.471681 1 -1.84887 0.382914 1 -1.91503 0.29046 1 -1.96275 0.195208 1 -1.99157 0.0980762 1 -2.00121 0 1 -1.99157 -0.0980762 1 -1.96275 -0.195208 1 -1.91503 -0.29046 1 -1.84887 -0.382914 1 -1.76491 -0.471681 1 -1.66394 -0.555905 1 -1.54695 -0.634776 1 -1.41507 -0.707533 1 -1.26955 -0.773476 1 -1.11181 -0.831971 1 -0.943362 -0.882453 1 -0.765828 -0.924436 1 -0.580919 -0.957517 1 -0.390416 -0.981376 1 -0.196152 -0.995784 1 0 -1.0006 1 0.196152 -0.995784 1 0.390416 -0.981376 1 0.580919 -0.957517 1 0.765828 -0.924436 1 0.943362 -0.882453 1 1.11181 -0.831971 1 1.26955 -0.773476 1 1.41507 -0.707533 1 1.54695 -0.634776 1 1.66394 -0.555905 1 1.76491 -0.471681 1 1.84887 -0.382914 1 1.91503 -0.29046 1 1.96275 -0.195208 1 1.99157 -0.0980762 1"/>
  </asset>

  <worldbody>
    <geom name="floor" size="16 11 0.1" pos="15 10 0" type="plane" material="floor_mat"/>
    <site name="landmark0" size="0.3" pos="12 4 0.01" group="2" rgba="0.9 0.75 0.1 1"/>
    <site name="target0" size="1" pos="25 15 0.01" group="2" rgba="0.2 0.8 0.2 0.4"/>
    <light pos="15 10 50" type="directional"/>
    <body name="wall_south" pos="15 -0.5 0.5">
      <geom name="wall_south" size="16 0.5 0.5" type="box" conaffinity="3" rgba="0.5 0.5 0.55 1" density="0"/>
    </body>
    <body name="wall_east" pos="30.5 10 0.5">
      <geom name="wall_east" size="0.5 11 0.5" type="box" conaffinity="3" rgba="0.5 0.5 0.55 1" density="0"/>
    </body>
    <body name="wall_north" pos="15 20.5 0.5">
      <geom name="wall_north" size="16 0.5 0.5" type="box" conaffinity="3" rgba="0.5 0.5 0.55 1" density="0"/>
    </body>
    <body name="wall_west" pos="-0.5 10 0.5">
      <geom name="wall_west" size="0.5 11 0.5" type="box" conaffinity="3" rgba="0.5 0.5 0.55 1" density="0"/>
    </body>
    <body name="obstacle0" pos="15 12 0" quat="0.968912 0 0 0.247404">
      <geom name="obstacle0" pos="0 0 -3.9968e-15" quat="1 0 0 0" type="mesh" conaffinity="3" rgba="0.75 0.3 0.25 1" density="0" mesh="obstacle0_prism"/>
    </body>
    <body name="car0" pos="5 5 0.3" quat="0.973249 0 0 0.229753">
      <joint name="car0_free" type="free"/>
      <geom name="car0_chassis" size="0.8 0.6 0.15" type="box" conaffinity="3" rgba="0.2 0.4 0.8 1" density="300"/>
      <site name="car0_ref" size="0.05"/>
      <site name="car0_rear_axle" size="0.05" pos="-0.8 0 0"/>
      <body name="car0_rear_left_wheel" pos="-0.8 0.6 0">
        <joint name="car0_rear_left_spin" damping="1" axis="0 1 0"/>
        <geom name="car0_rear_left_tyre" size="0.3 0.1 0.3" type="ellipsoid" contype="2" conaffinity="2" rgba="0.1 0.1 0.1 1" density="0"/>
        <geom name="car0_rear_left_rim" size="0.3 0.1" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.3 0.3 0.3 0.5" density="500"/>
      </body>
      <body name="car0_rear_right_wheel" pos="-0.8 -0.6 0">
        <joint name="car0_rear_right_spin" damping="1" axis="0 1 0"/>
        <geom name="car0_rear_right_tyre" size="0.3 0.1 0.3" type="ellipsoid" contype="2" conaffinity="2" rgba="0.1 0.1 0.1 1" density="0"/>
        <geom name="car0_rear_right_rim" size="0.3 0.1" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.3 0.3 0.3 0.5" density="500"/>
      </body>
      <body name="car0_front_left_knuckle" pos="0.8 0.6 0">
        <joint name="car0_front_left_steer" range="-1.37115 1.37115"/>
        <geom name="car0_front_left_knuckle_pin" size="0.05 0.15" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.6 0.6 0.6 1" density="500"/>
        <body name="car0_front_left_wheel">
          <joint name="car0_front_left_spin" axis="0 1 0"/>
          <geom name="car0_front_left_tyre" size="0.3 0.1 0.3" type="ellipsoid" contype="2" conaffinity="2" rgba="0.1 0.1 0.1 1" density="0"/>
          <geom name="car0_front_left_rim" size="0.3 0.1" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.3 0.3 0.3 0.5" density="500"/>
        </body>
      </body>
      <body name="car0_front_right_knuckle" pos="0.8 -0.6 0">
        <joint name="car0_front_right_steer" range="-1.37115 1.37115"/>
        <geom name="car0_front_right_knuckle_pin" size="0.05 0.15" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.6 0.6 0.6 1" density="500"/>
        <body name="car0_front_right_wheel">
          <joint name="car0_front_right_spin" axis="0 1 0"/>
          <geom name="car0_front_right_tyre" size="0.3 0.1 0.3" type="ellipsoid" contype="2" conaffinity="2" rgba="0.1 0.1 0.1 1" density="0"/>
          <geom name="car0_front_right_rim" size="0.3 0.1" quat="0.707107 0.707107 0 0" type="cylinder" contype="0" conaffinity="0" group="1" rgba="0.3 0.3 0.3 0.5" density="500"/>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <pair geom1="floor" geom2="car0_rear_left_tyre" name="car0_rear_left_road" solreffriction="0 -200"/>
    <pair geom1="floor" geom2="car0_rear_right_tyre" name="car0_rear_right_road" solreffriction="0 -200"/>
    <pair geom1="floor" geom2="car0_front_left_tyre" name="car0_front_left_road" solreffriction="0 -200"/>
    <pair geom1="floor" geom2="car0_front_right_tyre" name="car0_front_right_road" solreffriction="0 -200"/>
    <exclude body1="car0" body2="car0_front_left_wheel"/>
    <exclude body1="car0" body2="car0_front_right_wheel"/>
  </contact>

  <actuator>
    <general name="car0_torque_left" joint="car0_rear_left_spin" ctrlrange="-200 200"/>
    <general name="car0_torque_right" joint="car0_rear_right_spin" ctrlrange="-200 200"/>
    <general name="car0_servo_left" joint="car0_front_left_steer" ctrlrange="-1.37115 1.37115" input="pos" biastype="affine" gainprm="1000" biasprm="0 -1000 -54.107"/>
    <general name="car0_servo_right" joint="car0_front_right_steer" ctrlrange="-1.37115 1.37115" input="pos" biastype="affine" gainprm="1000" biasprm="0 -1000 -54.107"/>
  </actuator>

  <sensor>
    <framepos objtype="site" objname="car0_ref" name="car0_ref_pos"/>
    <framequat objtype="site" objname="car0_ref" name="car0_ref_quat"/>
    <framelinvel objtype="site" objname="car0_ref" name="car0_ref_linvel"/>
    <frameangvel objtype="site" objname="car0_ref" name="car0_ref_angvel"/>
    <velocimeter site="car0_rear_axle" name="car0_rear_vel"/>
    <jointvel joint="car0_rear_left_spin" name="car0_spin_rear_left"/>
    <jointvel joint="car0_rear_right_spin" name="car0_spin_rear_right"/>
    <jointvel joint="car0_front_left_spin" name="car0_spin_front_left"/>
    <jointvel joint="car0_front_right_spin" name="car0_spin_front_right"/>
    <jointpos joint="car0_front_left_steer" name="car0_steer_left"/>
    <jointpos joint="car0_front_right_steer" name="car0_steer_right"/>

    <actuatorfrc actuator="car0_torque_left" name="car0_force_torque_left"/>

    <actuatorfrc actuator="car0_torque_right" name="car0_force_torque_right"/>

    <actuatorfrc actuator="car0_servo_left" name="car0_force_servo_left"/>

    <actuatorfrc actuator="car0_servo_right" name="car0_force_servo_right"/>
    <contact subtree1="car0" name="car0_contacts_all"/>
    <contact subtree1="car0" geom2="floor" name="car0_contacts_floor"/>
  </sensor>

  <custom>
    <numeric name="tyre_cornering_stiffness" size="1" data="20.9"/>
    <text name="tyre" data="compliant"/>
  </custom>
</mujoco>
