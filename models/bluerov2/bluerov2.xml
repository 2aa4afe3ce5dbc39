<!--
  BlueROV2 (standard, "vectored" frame, six T200 thrusters) as an MJCF vehicle.

  Frames: the MuJoCo world IS the NED frame (x north, y east, z down, gravity +z) and the body
  frame is FRD with its origin at the centre of gravity (CG). Every position below is in the
  body frame about the CG, in metres. Sources that use FLU (Gazebo/ROS) were converted with
  (x, y, z)_FLU -> (x, -y, -z)_FRD.

  No pool-identified parameter set exists for the standard frame; the numbers are the most
  defensible published ones (docs/vehicles.md lists each with its source):
    [BR]   Blue Robotics, BlueROV2 technical specifications (dimensions, net buoyancy)
    [T200] Blue Robotics, T200 thruster performance data sheet (Sept 2019)
    [Wu]   C.-J. Wu (2018), "6-DoF modelling and control of a remotely operated vehicle",
           Flinders University thesis (mass, buoyancy, CB offset, linear damping)
    [GZ]   the public Gazebo model bluerov2_gz (thruster positions and directions)
    [vB]   von Benzon et al. (2022), J. Mar. Sci. Eng. 10(12) 1898 (thruster lag, eq. 19)
    [MJ]   MuJoCo documentation, "Fluid forces" (ellipsoid model)

  How each hydrodynamic term is carried (auv_mj.physics.hydrodynamics):
    * quadratic drag (translational and angular), Kutta lift, Magnus force and the velocity
      terms of the added mass: MuJoCo's ellipsoid fluid model on the hull box, with its
      default fluidcoef (0.5 0.25 1.5 1.0 1.0) [MJ]. A box's half-sizes are the semi-axes.
      Along the body axes this gives quadratic drag 47.2 / 53.1 / 60.7 N s^2/m^2 and angular
      drag 0.58 / 1.16 / 0.92 N m s^2 (the surge figure agrees with the flume drag area
      C_D A = 0.09 m^2 of Gabl et al. 2021, Ocean Eng. 234);
    * the acceleration part of the SAME added mass: MuJoCo derives virtual masses
      5.89 / 9.93 / 16.91 kg and virtual inertias 0.0117 / 0.0599 / 0.0155 kg m^2 from the
      hull (geom_fluid[6:12] x density); auv_mj adds them to the mass matrix every step
      (translational block R M_A R^T in the world frame, rotational block in the body frame);
    * linear damping: custom body-frame terms (<numeric name="linear_damping">);
    * weight: MuJoCo's gravity at the CG; buoyancy rho g V: a world-vertical force at site
      `cb`, applied by auv_mj (<numeric name="displaced_volume"> switches it on).
  The hull geom sits at the CG because MuJoCo applies its fluid forces at the geom centre.

  The COM sits 1e-6 m below the body origin so that MuJoCo stores the free body's mass matrix
  dense (a "simple" body is stored diagonally and the added-mass block could not be injected);
  its moment, m g 1e-6 m sin(angle), is 5e-5 of the buoyancy righting moment.

  Pitch is not actuated by this layout (ArduSub frame "vectored": roll, yaw, heave, forward,
  lateral). The horizontal thrusters sit 0.011 m below the CG, so full surge thrust
  (118.6 N) pitches the nose up (1.3 N m against the 2.3 N m of the buoyancy righting moment).
-->
<mujoco model="bluerov2">
  <compiler angle="radian" autolimits="true"/>
  <!-- gravity 9.81 m/s^2 along +z (NED down); sea-level fresh water 1000 kg/m^3, inviscid;
       Euler at 1 ms as the other vehicles (the run's dt overrides the timestep) -->
  <option timestep="0.001" gravity="0 0 9.81" density="1000" viscosity="0" integrator="Euler"/>

  <custom>
    <!-- displaced volume V, m^3: buoyancy rho g V = W + 2 N = 112.815 + 2 = 114.815 N
         (W = 11.5 kg x 9.81 m/s^2 [Wu]: W 112.8 N, B 114.8 N; [BR]: net buoyancy +0.2 kg),
         V = 114.815 / (1000 x 9.81). Presence of this entry switches buoyancy on. -->
    <numeric name="displaced_volume" data="0.0117038736"/>
    <!-- linear damping D_l, diagonal, magnitudes entering as -D_l nu, N s/m (surge, sway,
         heave) and N m s/rad (roll, pitch, yaw) [Wu] -->
    <numeric name="linear_damping" data="4.03 6.22 5.18 0.07 0.07 0.07"/>
  </custom>

  <visual>
    <global offwidth="1280" offheight="720"/>
  </visual>

  <default>
    <default class="t200">
      <site size="0.015" rgba="0.1 0.1 0.1 1"/>
    </default>
  </default>

  <worldbody>
    <light name="sun" pos="0 0 -20" dir="0 0 1" directional="true"/>
    <body name="auv" pos="0 0 0">
      <freejoint name="auv"/>
      <!-- mass 11.5 kg [Wu]; inertia of a uniform 0.457 x 0.338 x 0.254 m box of 11.5 kg,
           I = m (b^2 + c^2) / 12: 0.1713 / 0.2620 / 0.3096 kg m^2 (no identified value exists;
           [Wu] uses 0.16 on all axes) -->
      <inertial pos="0 0 1e-6" mass="11.5" diaginertia="0.17131 0.26197 0.30963"/>
      <!-- hull: box 0.457 x 0.338 x 0.254 m [BR] (half-sizes 0.2285 0.169 0.127) at the CG,
           carrying MuJoCo's ellipsoid fluid model with the default fluidcoef [MJ] -->
      <geom name="hull" type="box" size="0.2285 0.169 0.127" mass="0" rgba="0.15 0.35 0.8 0.5"
            fluidshape="ellipsoid" fluidcoef="0.5 0.25 1.5 1.0 1.0" contype="0" conaffinity="0"/>
      <!-- centre of buoyancy 0.02 m above the CG [Wu] (other sources 0.01-0.05 m) -->
      <site name="cb" pos="0 0 -0.02" size="0.015" rgba="0.2 0.8 0.2 1"/>
      <site name="nav" pos="0 0 0" size="0.02"/>
      <!-- navigation sensors (docs/navigation.md), FRD from the CG, approximate positions on
           the BlueROV2 frame: imu = the flight controller (Navigator / Pixhawk) in the 4-inch
           electronics enclosure on the centreline, above the CG (gyro, accelerometer and the
           attitude it computes, the AHRS); dvl = Water Linked DVL A50 on the rear skid,
           facing down; depth = Blue Robotics Bar30 on the enclosure's rear end cap; usbl =
           the Water Linked Underwater GPS locator on the top rear of the frame.
           Site frames = body frame (unrotated). -->
      <site name="imu" pos="0.02 0 -0.04" size="0.01" rgba="0.9 0.6 0.1 1"/>
      <site name="dvl" pos="-0.15 0 0.11" size="0.01" rgba="0.9 0.6 0.1 1"/>
      <site name="depth" pos="-0.16 0.03 -0.04" size="0.01" rgba="0.9 0.6 0.1 1"/>
      <site name="usbl" pos="-0.17 0 -0.13" size="0.01" rgba="0.9 0.6 0.1 1"/>
      <!-- thrusters [GZ], converted to FRD about the CG: the Gazebo CoM is 0.011 m above the
           model origin, so z_CG = z_origin + 0.011 m. Sites are unrotated (site frame = body
           frame); each actuator's gear is the unit direction of positive thrust. -->
      <site name="thruster1" class="t200" pos="0.14 0.092 0.011"/>   <!-- front right horizontal -->
      <site name="thruster2" class="t200" pos="0.14 -0.092 0.011"/>  <!-- front left horizontal -->
      <site name="thruster3" class="t200" pos="-0.15 0.092 0.011"/>  <!-- rear right horizontal -->
      <site name="thruster4" class="t200" pos="-0.15 -0.092 0.011"/> <!-- rear left horizontal -->
      <site name="thruster5" class="t200" pos="0 0.109 -0.066"/>     <!-- right vertical -->
      <site name="thruster6" class="t200" pos="0 -0.109 -0.066"/>    <!-- left vertical -->
    </body>
  </worldbody>

  <!-- T200 at 14.8 V [T200], interpolated between 14 V (+44.4 / -34.5 N) and 16 V
       (+51.4 / -39.9 N): ctrlrange +47.2 N forward, -36.7 N reverse (ctrl = thrust in N, gain 1).
       First-order lag dynprm 0.029 s: the first-moment equivalent of the identified T200 response
       of [vB] eq. 19 (63 % at ~20 ms); the same value is used for the Heavy.
       Directions of positive thrust [GZ] (the ArduSub "vectored" mixing agrees); 0.7071067811865476 =
       1/sqrt(2). A positive command on a vertical thruster pushes down (+z). -->
  <actuator>
    <general name="thruster1" site="thruster1" gear="-0.7071067811865476 0.7071067811865476 0 0 0 0"
             ctrlrange="-36.7 47.2" gainprm="1" biastype="none" dyntype="filterexact" dynprm="0.029"/>
    <general name="thruster2" site="thruster2" gear="-0.7071067811865476 -0.7071067811865476 0 0 0 0"
             ctrlrange="-36.7 47.2" gainprm="1" biastype="none" dyntype="filterexact" dynprm="0.029"/>
    <general name="thruster3" site="thruster3" gear="0.7071067811865476 0.7071067811865476 0 0 0 0"
             ctrlrange="-36.7 47.2" gainprm="1" biastype="none" dyntype="filterexact" dynprm="0.029"/>
    <general name="thruster4" site="thruster4" gear="0.7071067811865476 -0.7071067811865476 0 0 0 0"
             ctrlrange="-36.7 47.2" gainprm="1" biastype="none" dyntype="filterexact" dynprm="0.029"/>
    <general name="thruster5" site="thruster5" gear="0 0 1 0 0 0"
             ctrlrange="-36.7 47.2" gainprm="1" biastype="none" dyntype="filterexact" dynprm="0.029"/>
    <general name="thruster6" site="thruster6" gear="0 0 1 0 0 0"
             ctrlrange="-36.7 47.2" gainprm="1" biastype="none" dyntype="filterexact" dynprm="0.029"/>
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
