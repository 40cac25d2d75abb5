<mujoco model="sliding_sleeve">
  <!-- Everything that is not the rod: the sleeve on its horizontal slide, its drive, the frictionless
       guide (continuous walls ending in a short bounded flare), lights, cameras and the classes the rod
       builder (mjsim/builder.py) uses. Sizes are for the exp130 strip (2.04 x 25.33 mm, L = 0.8 m); the
       builder re-derives them from the parameters. Derivations: models/README.md. -->
  <compiler angle="radian" autolimits="true"/>
  <!-- energy is not enabled here: MuJoCo would compute it at every step (~1.1x the cost); mjsim evaluates
       it at the output samples with mj_energyPos/mj_energyVel -->
  <option timestep="1e-4" integrator="discrete" gravity="0 0 -9.81" cone="pyramidal"/>

  <visual>
    <global offwidth="1280" offheight="720"/>
    <quality shadowsize="0" offsamples="0"/>
  </visual>

  <default>
    <default class="sleeve">
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0"/>
      </default>
      <default class="guide">
        <!-- Frictionless (condim 1) and stiff; priority 1 so these solref/solimp, not a mix with the rod's,
             set every guide contact (models/README.md). -->
        <geom contype="0" conaffinity="1" condim="1" priority="1" group="3" density="0" solref="2e-4 1"
              solimp="0.9999 0.9999 0.001" rgba="0.55 0.6 0.65 0.35"/>
      </default>
    </default>
    <default class="rod">
      <joint type="hinge" axis="0 1 0" damping="0" armature="0"/>
      <default class="rod_visual">
        <geom type="capsule" contype="0" conaffinity="0" group="1" density="0" rgba="0.12 0.12 0.14 1"/>
      </default>
      <default class="rod_node">
        <!-- The only rod geoms that collide: one sphere of radius H/2 at each node. -->
        <geom type="sphere" contype="1" conaffinity="0" condim="1" group="3" density="0"
              rgba="0.9 0.4 0.1 1"/>
      </default>
      <default class="tip_mass">
        <geom type="cylinder" contype="0" conaffinity="0" group="1" density="0" rgba="0.75 0.72 0.66 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <light name="key" pos="0.6 -1.2 1.2" dir="-0.4 0.8 -0.6" directional="true" castshadow="false"/>
    <light name="fill" pos="-0.8 -0.6 0.6" dir="0.6 0.5 -0.3" directional="true" diffuse="0.3 0.3 0.3"
           castshadow="false"/>
    <camera name="front" pos="0 -1.6 0.2" xyaxes="1 0 0 0 0 1" fovy="40"/>
    <camera name="exit_closeup" pos="0 -0.35 0.04" xyaxes="1 0 0 0 0 1" fovy="30"/>

    <body name="sleeve" childclass="sleeve">
      <!-- The exit is the sleeve frame's origin; the sleeve hangs below it. -->
      <inertial pos="0 0 -0.4" mass="5" diaginertia="0.3 0.3 0.01"/>
      <joint name="sleeve_slide" type="slide" axis="1 0 0" damping="0"/>
      <site name="sleeve_exit" pos="0 0 0" size="0.004" rgba="0.9 0.1 0.1 1" group="2"/>
      <geom name="sleeve_housing_left" class="visual" type="box" pos="-0.0131 0 -0.41" size="0.006 0.02 0.41"
            rgba="0.3 0.35 0.4 0.5"/>
      <geom name="sleeve_housing_right" class="visual" type="box" pos="0.0131 0 -0.41" size="0.006 0.02 0.41"
            rgba="0.3 0.35 0.4 0.5"/>
      <!-- Guide: plane walls at x = +-(H/2 + clearance) from the rod's lowest reach up to the exit ... -->
      <geom name="guide_wall_left" class="guide" type="box" pos="-0.00602 0 -0.41" size="0.005 0.02 0.41"/>
      <geom name="guide_wall_right" class="guide" type="box" pos="0.00602 0 -0.41" size="0.005 0.02 0.41"/>
      <!-- ... ending in a bounded flare: ellipsoids whose vertex is at the exit, radius of curvature
           c^2/a = 0.6 m there, 50 mm tall, so nothing above 50 mm can touch the guide. -->
      <geom name="guide_flare_left" class="guide" type="ellipsoid" pos="-0.0052 0 0" size="0.004167 0.02 0.05"/>
      <geom name="guide_flare_right" class="guide" type="ellipsoid" pos="0.0052 0 0" size="0.004167 0.02 0.05"/>
    </body>
  </worldbody>

  <actuator>
    <!-- Sleeve kinematics u_g(t): PD tracking, target u_g in ctrl of sleeve_drive and du_g/dt in ctrl of
         sleeve_drive_velocity (velocity feed-forward); the builder adds the inertial feed-forward. -->
    <position name="sleeve_drive" joint="sleeve_slide" kp="4.9e5" ctrlrange="-0.5 0.5"/>
    <velocity name="sleeve_drive_velocity" joint="sleeve_slide" kv="3.1e3" ctrlrange="-20 20"/>
  </actuator>
</mujoco>
