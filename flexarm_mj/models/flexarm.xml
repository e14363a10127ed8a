<mujoco model="flexarm">
  <compiler angle="radian" inertiafromgeom="false"/>

  <option timestep="0.0001" integrator="implicitfast">
    <flag contact="disable"/>
  </option>

  <worldbody>
    <body name="link1_seg0">
      <inertial pos="0.025 0 0" mass="0.0075" diaginertia="0.300002 0.300002 0.300002"/>
      <joint name="theta1"/>
      <geom size="0.018 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.08 0.16 0.42 1" mass="0"/>
      <body name="link1_seg1" pos="0.05 0 0">
        <inertial pos="0.05 0 0" mass="0.015" diaginertia="1.25e-05 1.25e-05 1.25e-05"/>
        <joint name="link1_flex1" stiffness="14" damping="0.0521337"/>
        <geom size="0.018 0.05" pos="0.05 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.08 0.16 0.42 1" mass="0"/>
        <body name="link1_seg2" pos="0.1 0 0">
          <inertial pos="0.05 0 0" mass="0.015" diaginertia="1.25e-05 1.25e-05 1.25e-05"/>
          <joint name="link1_flex2" stiffness="14" damping="0.0521337"/>
          <geom size="0.018 0.05" pos="0.05 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.08 0.16 0.42 1" mass="0"/>
          <body name="link1_seg3" pos="0.1 0 0">
            <inertial pos="0.05 0 0" mass="0.015" diaginertia="1.25e-05 1.25e-05 1.25e-05"/>
            <joint name="link1_flex3" stiffness="14" damping="0.0521337"/>
            <geom size="0.018 0.05" pos="0.05 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.08 0.16 0.42 1" mass="0"/>
            <body name="link1_seg4" pos="0.1 0 0">
              <inertial pos="0.05 0 0" mass="0.015" diaginertia="1.25e-05 1.25e-05 1.25e-05"/>
              <joint name="link1_flex4" stiffness="14" damping="0.0521337"/>
              <geom size="0.018 0.05" pos="0.05 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.08 0.16 0.42 1" mass="0"/>
              <body name="link1_seg5" pos="0.1 0 0">
                <inertial pos="0.05 0 0" mass="0.015" diaginertia="1.25e-05 1.25e-05 1.25e-05"/>
                <joint name="link1_flex5" stiffness="14" damping="0.0521337"/>
                <geom size="0.018 0.05" pos="0.05 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.08 0.16 0.42 1" mass="0"/>
                <body name="link1_seg6" pos="0.1 0 0">
                  <inertial pos="0.05 0 0" mass="0.015" diaginertia="1.25e-05 1.25e-05 1.25e-05"/>
                  <joint name="link1_flex6" stiffness="14" damping="0.0521337"/>
                  <geom size="0.018 0.05" pos="0.05 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.08 0.16 0.42 1" mass="0"/>
                  <body name="link1_seg7" pos="0.1 0 0">
                    <inertial pos="0.05 0 0" mass="0.015" diaginertia="1.25e-05 1.25e-05 1.25e-05"/>
                    <joint name="link1_flex7" stiffness="14" damping="0.0521337"/>
                    <geom size="0.018 0.05" pos="0.05 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.08 0.16 0.42 1" mass="0"/>
                    <body name="link1_seg8" pos="0.1 0 0">
                      <inertial pos="0.05 0 0" mass="0.015" diaginertia="1.25e-05 1.25e-05 1.25e-05"/>
                      <joint name="link1_flex8" stiffness="14" damping="0.0521337"/>
                      <geom size="0.018 0.05" pos="0.05 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.08 0.16 0.42 1" mass="0"/>
                      <body name="link1_seg9" pos="0.1 0 0">
                        <inertial pos="0.05 0 0" mass="0.015" diaginertia="1.25e-05 1.25e-05 1.25e-05"/>
                        <joint name="link1_flex9" stiffness="14" damping="0.0521337"/>
                        <geom size="0.018 0.05" pos="0.05 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.08 0.16 0.42 1" mass="0"/>
                        <body name="link1_seg10" pos="0.1 0 0">
                          <inertial pos="0.0493902 0 0" mass="0.3075" diaginertia="6.13567e-06 6.13567e-06 6.13567e-06"/>
                          <joint name="link1_flex10" stiffness="14" damping="0.0521337"/>
                          <geom size="0.018 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.08 0.16 0.42 1" mass="0"/>
                          <site name="elbow" size="0.02" pos="0.05 0 0" rgba="0.2 0.2 0.2 1"/>
                          <body name="link2_seg0" pos="0.05 0 0">
                            <inertial pos="0.025 0 0" mass="0.0075" diaginertia="0.0500016 0.0500016 0.0500016"/>
                            <joint name="theta2"/>
                            <geom size="0.018 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.05 0.38 0.62 1" mass="0"/>
                            <body name="link2_seg1" pos="0.05 0 0">
                              <inertial pos="0.05 0 0" mass="0.015" diaginertia="1.25e-05 1.25e-05 1.25e-05"/>
                              <joint name="link2_flex1" stiffness="14" damping="0.0521337"/>
                              <geom size="0.018 0.05" pos="0.05 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.05 0.38 0.62 1" mass="0"/>
                              <body name="link2_seg2" pos="0.1 0 0">
                                <inertial pos="0.05 0 0" mass="0.015" diaginertia="1.25e-05 1.25e-05 1.25e-05"/>
                                <joint name="link2_flex2" stiffness="14" damping="0.0521337"/>
                                <geom size="0.018 0.05" pos="0.05 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.05 0.38 0.62 1" mass="0"/>
                                <body name="link2_seg3" pos="0.1 0 0">
                                  <inertial pos="0.05 0 0" mass="0.015" diaginertia="1.25e-05 1.25e-05 1.25e-05"/>
                                  <joint name="link2_flex3" stiffness="14" damping="0.0521337"/>
                                  <geom size="0.018 0.05" pos="0.05 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.05 0.38 0.62 1" mass="0"/>
                                  <body name="link2_seg4" pos="0.1 0 0">
                                    <inertial pos="0.05 0 0" mass="0.015" diaginertia="1.25e-05 1.25e-05 1.25e-05"/>
                                    <joint name="link2_flex4" stiffness="14" damping="0.0521337"/>
                                    <geom size="0.018 0.05" pos="0.05 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.05 0.38 0.62 1" mass="0"/>
                                    <body name="link2_seg5" pos="0.1 0 0">
                                      <inertial pos="0.05 0 0" mass="0.015" diaginertia="1.25e-05 1.25e-05 1.25e-05"/>
                                      <joint name="link2_flex5" stiffness="14" damping="0.0521337"/>
                                      <geom size="0.018 0.05" pos="0.05 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.05 0.38 0.62 1" mass="0"/>
                                      <body name="link2_seg6" pos="0.1 0 0">
                                        <inertial pos="0.05 0 0" mass="0.015" diaginertia="1.25e-05 1.25e-05 1.25e-05"/>
                                        <joint name="link2_flex6" stiffness="14" damping="0.0521337"/>
                                        <geom size="0.018 0.05" pos="0.05 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.05 0.38 0.62 1" mass="0"/>
                                        <body name="link2_seg7" pos="0.1 0 0">
                                          <inertial pos="0.05 0 0" mass="0.015" diaginertia="1.25e-05 1.25e-05 1.25e-05"/>
                                          <joint name="link2_flex7" stiffness="14" damping="0.0521337"/>
                                          <geom size="0.018 0.05" pos="0.05 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.05 0.38 0.62 1" mass="0"/>
                                          <body name="link2_seg8" pos="0.1 0 0">
                                            <inertial pos="0.05 0 0" mass="0.015" diaginertia="1.25e-05 1.25e-05 1.25e-05"/>
                                            <joint name="link2_flex8" stiffness="14" damping="0.0521337"/>
                                            <geom size="0.018 0.05" pos="0.05 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.05 0.38 0.62 1" mass="0"/>
                                            <body name="link2_seg9" pos="0.1 0 0">
                                              <inertial pos="0.05 0 0" mass="0.015" diaginertia="1.25e-05 1.25e-05 1.25e-05"/>
                                              <joint name="link2_flex9" stiffness="14" damping="0.0521337"/>
                                              <geom size="0.018 0.05" pos="0.05 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.05 0.38 0.62 1" mass="0"/>
                                              <body name="link2_seg10" pos="0.1 0 0">
                                                <inertial pos="0.0482558 0 0" mass="0.1075" diaginertia="5.92297e-06 5.92297e-06 5.92297e-06"/>
                                                <joint name="link2_flex10" stiffness="14" damping="0.0521337"/>
                                                <geom size="0.018 0.025" pos="0.025 0 0" quat="0.707107 0 -0.707107 0" type="capsule" contype="0" conaffinity="0" rgba="0.05 0.38 0.62 1" mass="0"/>
                                                <site name="tip" size="0.02" pos="0.05 0 0" rgba="0.9 0.2 0.1 1"/>
                                              </body>
                                            </body>
                                          </body>
                                        </body>
                                      </body>
                                    </body>
                                  </body>
                                </body>
                              </body>
                            </body>
                          </body>
                        </body>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="hub_motor" joint="theta1" ctrlrange="-50 50" ctrllimited="true"/>
    <general name="elbow_motor" joint="theta2" ctrlrange="-20 20" ctrllimited="true"/>
  </actuator>

  <sensor>
    <jointpos joint="theta1" name="theta1_pos"/>
    <jointpos joint="theta2" name="theta2_pos"/>
    <jointvel joint="theta1" name="theta1_vel"/>
    <jointvel joint="theta2" name="theta2_vel"/>
    <framepos objtype="site" objname="tip" name="tip_pos"/>
  </sensor>
</mujoco>
