<!--
  The AUV of Elhaki & Shojaei (2020), Section 4, as an MJCF vehicle.

  Frames: the MuJoCo world IS the NED frame (x north, y east, z down) and the body frame is
  FRD, so poses need no conversion (docs/physics.md). Gravity is off: the paper's restoring vector
  g(q) is applied by auv_mj.physics.hydrodynamics from the coefficients below.

  Inertia (docs/physics.md): the rigid body carries mass 17.5 kg (the sway entry of the total M,
  the smallest translational mass) and the full rotational inertia diag(22.5, 22.5, 15).
  The translational added mass M_A = diag(7.5, 0, 12.5) is split in two exact parts:
    * MuJoCo's ellipsoid fluid model applies its velocity terms (Kirchhoff/Munk); its
      virtual masses geom_fluid[6:12] are set from M_A at load time and its drag and lift
      coefficients are zero (fluidcoef="0 0 0 0 0");
    * the acceleration term -M_A nu_dot is added to the mass matrix each step (split step).
  The COM sits 1e-6 m off the joint so that MuJoCo stores the free body's mass matrix dense
  (a "simple" body is stored diagonally and the added-mass block could not be injected).

  The hydrodynamic coefficients of the paper's eq. (1) live in <custom>; overrides from a
  scenario are applied to this tree by auv_mj.physics.vehicle before compiling.
-->
<mujoco model="elhaki2020">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" gravity="0 0 0" density="1000" viscosity="0" integrator="Euler"/>

  <custom>
    <!-- total inertia M = M_RB + M_A, diagonal, kg and kg m^2 (surge, sway, heave, roll, pitch, yaw) -->
    <numeric name="mass_matrix" data="25 17.5 30 22.5 22.5 15"/>
    <!-- linear damping D, diagonal, N s/m and N m s/rad -->
    <numeric name="linear_damping" data="30 30 30 30 20 20"/>
    <!-- unmodelled dynamics H_i(x) = a x + b x|x| + c x^3, entering with + on the right-hand side -->
    <numeric name="unmodeled" data="0.5 0.25 0.15"/>
    <!-- restoring g(q) = [0, 0, 0, -c1 sin(phi) cos(theta), -c2 sin(theta), 0], entering as -g(q)
         (the paper's printed sign, which destabilises roll and pitch; negative values give the
         physical restoring sign) -->
    <numeric name="restoring" data="1 5"/>
  </custom>

  <visual>
    <global offwidth="1280" offheight="720"/>
  </visual>

  <default>
    <default class="thruster">
      <general ctrlrange="-80 80" gainprm="1" biastype="none"/>
    </default>
  </default>

  <worldbody>
    <light name="sun" pos="0 0 -20" dir="0 0 1" directional="true"/>
    <body name="auv" pos="0 0 0">
      <freejoint name="auv"/>
      <inertial pos="0 0 1e-6" mass="17.5" diaginertia="22.5 22.5 15"/>
      <!-- hull: carries the ellipsoid fluid model (added-mass velocity terms only) -->
      <geom name="hull" type="ellipsoid" size="1.0 0.3 0.3" mass="0" rgba="0.95 0.75 0.1 1"
            fluidshape="ellipsoid" fluidcoef="0 0 0 0 0" contype="0" conaffinity="0"/>
      <geom name="fin_top" type="box" size="0.12 0.01 0.12" pos="-0.9 0 -0.3" mass="0"
            rgba="0.2 0.2 0.2 1" contype="0" conaffinity="0"/>
      <geom name="fin_side" type="box" size="0.12 0.12 0.01" pos="-0.9 0 0" mass="0"
            rgba="0.2 0.2 0.2 1" contype="0" conaffinity="0"/>
      <geom name="nose" type="capsule" fromto="0.85 0 0 1.05 0 0" size="0.05" mass="0"
            rgba="0.8 0.1 0.1 1" contype="0" conaffinity="0"/>
      <site name="nav" pos="0 0 0" size="0.02"/>
      <!-- navigation sensors (docs/navigation.md): the paper's vehicle carries none, so all
           four sites sit at the CG (no lever arms). Site frames = body frame. -->
      <site name="imu" pos="0 0 0" size="0.01"/>
      <site name="dvl" pos="0 0 0" size="0.01"/>
      <site name="depth" pos="0 0 0" size="0.01"/>
      <site name="usbl" pos="0 0 0" size="0.01"/>
      <site name="thrust" pos="0 0 0" size="0.02"/>
    </body>
  </worldbody>

  <!-- six generalized thrusters on a site at the COM, unit body-frame gears; ctrlrange is the
       paper's [B_m, B_M] = [-80, 80] with l = 1 -->
  <actuator>
    <general name="surge" class="thruster" site="thrust" gear="1 0 0 0 0 0"/>
    <general name="sway" class="thruster" site="thrust" gear="0 1 0 0 0 0"/>
    <general name="heave" class="thruster" site="thrust" gear="0 0 1 0 0 0"/>
    <general name="roll" class="thruster" site="thrust" gear="0 0 0 1 0 0"/>
    <general name="pitch" class="thruster" site="thrust" gear="0 0 0 0 1 0"/>
    <general name="yaw" class="thruster" site="thrust" gear="0 0 0 0 0 1"/>
  </actuator>

  <sensor>
    <framepos name="nav_pos" objtype="site" objname="nav"/>
    <framequat name="nav_quat" objtype="site" objname="nav"/>
    <!-- navigation sensors: MuJoCo's true signals; rate, noise, bias, latency and dropouts
         are added by the testbed (auv_mj/physics/navigation.py) -->
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_accel" site="imu"/>
    <framequat name="ahrs_quat" objtype="site" objname="imu"/>
    <velocimeter name="dvl_vel" site="dvl"/>
    <framepos name="depth_pos" objtype="site" objname="depth"/>
    <framepos name="usbl_pos" objtype="site" objname="usbl"/>
  </sensor>
</mujoco>
