<!--
  BlueROV2 Heavy (eight T200 thrusters, fully actuated in 6 DOF) as an MJCF vehicle, with the
  pool-identified parameter set of von Benzon et al. (2022), "An Open-Source Benchmark
  Simulator: Control of a BlueROV2 Underwater Robot", J. Mar. Sci. Eng. 10(12) 1898,
  Table A1 [vB-A1] (transcribed identically by several public re-implementations).

  Frames: the MuJoCo world IS the NED frame (x north, y east, z down, gravity +z) and the body
  frame is FRD with its origin at the centre of gravity (CG). Positions are in the body frame
  about the CG, in metres. Damping and added-mass coefficients are magnitudes (Fossen's
  -M_A nu_dot - C_A(nu) nu - D(nu) nu).

  How each term of Table A1 is carried (auv_mj.physics.hydrodynamics) and why:
    * quadratic TRANSLATIONAL drag 141 / 217 / 190 N s^2/m^2: MuJoCo's ellipsoid fluid model
      on the invisible geom `drag_ellipsoid` at the CG. With C_slender = 0 the pure-axis drag of
      an ellipsoid is rho C_blunt pi (product of the other two semi-axes), so three axis
      coefficients fit exactly: b/a = X/Y, c/a = X/Z, C_blunt a^2 = X / (rho pi (b/a)(c/a)),
      i.e. semi-axes 0.431457 / 0.280347 / 0.320186 m with C_blunt = 0.5 (C_slender, C_angular,
      C_Kutta, C_Magnus = 0). The ellipsoid is a drag fit, not the hull. Along the body axes
      this equals Fossen's X_u|u| u|u| exactly; OFF the axes MuJoCo's law
      f = -rho C_blunt A_proj(v^) |v| v (projected area of the ellipsoid) differs from Fossen's
      diagonal -diag(X_u|u|, Y_v|v|, Z_w|w|) |v_i| v_i: this vehicle uses MuJoCo's law.
      (Moving at 45 deg between surge and sway, MuJoCo's law gives 1.53 times the drag magnitude
      of Fossen's diagonal form, 197.5 against 129.4 N s^2/m^2 times speed^2.)
    * quadratic ROTATIONAL drag 1.19 / 0.47 / 1.5 N m s^2: custom Fossen terms
      -K_p|p| |p| p etc. (<numeric name="quadratic_damping">, translational entries 0): MuJoCo's
      angular drag of the fitted ellipsoid is fixed by its semi-axes and cannot match them.
    * added mass 6.36 / 7.12 / 18.68 kg and 0.189 / 0.135 / 0.222 kg m^2 (estimated in
      [vB-A1], not measured): the fitted ellipsoid's virtual masses and inertias
      (geom_fluid[6:12]) are overwritten with them at load time (<numeric name="added_mass">),
      so MuJoCo's Kirchhoff/Munk velocity terms use Table A1's values, and auv_mj adds the same
      matrix to the mass matrix every step (the acceleration part).
    * linear damping 13.7 / 0 / 33.0 / 0 / 0.8 / 0: custom terms (<numeric name="linear_damping">).
    * weight: MuJoCo's gravity at the CG; buoyancy rho g V: world-vertical force at site `cb`.
      With Table A1's m and V the vehicle is 0.98 N heavy in water (W 132.57 N, B 131.59 N).

  The COM sits 1e-6 m below the body origin so that MuJoCo stores the free body's mass matrix
  dense (needed for the added-mass injection); its moment is 1e-4 of the righting moment.
-->
<mujoco model="bluerov2_heavy">
  <compiler angle="radian" autolimits="true"/>
  <!-- gravity 9.82 m/s^2 along +z (NED down), the value of von Benzon et al.'s simulator code;
       water 1000 kg/m^3, inviscid; Euler at 1 ms (the run's dt overrides the timestep) -->
  <option timestep="0.001" gravity="0 0 9.82" density="1000" viscosity="0" integrator="Euler"/>

  <custom>
    <!-- displaced volume V = 0.0134 m^3 [vB-A1]: buoyancy rho g V = 131.59 N (switches buoyancy on) -->
    <numeric name="displaced_volume" data="0.0134"/>
    <!-- linear damping X_u, Y_v, Z_w (N s/m), K_p, M_q, N_r (N m s/rad) [vB-A1] -->
    <numeric name="linear_damping" data="13.7 0 33.0 0 0.8 0"/>
    <!-- custom quadratic damping, Fossen's diagonal -d_i |nu_i| nu_i, N s^2/m^2 and N m s^2:
         [vB-A1] gives 141 217 190 1.19 0.47 1.5; the translational 141 / 217 / 190 are carried
         by geom `drag_ellipsoid` (MuJoCo's fluid model), so they are 0 here -->
    <numeric name="quadratic_damping" data="0 0 0 1.19 0.47 1.5"/>
    <!-- added mass X_udot, Y_vdot, Z_wdot (kg), K_pdot, M_qdot, N_rdot (kg m^2) [vB-A1]: replaces
         the virtual masses/inertias MuJoCo would derive from the fitted ellipsoid's size -->
    <numeric name="added_mass" data="6.36 7.12 18.68 0.189 0.135 0.222"/>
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
      <!-- mass 13.5 kg, CG at the origin, inertia Ix Iy Iz 0.26 0.23 0.37 kg m^2 (CAD) [vB-A1] -->
      <inertial pos="0 0 1e-6" mass="13.5" diaginertia="0.26 0.23 0.37"/>
      <!-- quadratic translational drag fit (see the header): semi-axes in m, C_blunt 0.5, the
           other coefficients 0; invisible (group 5, transparent), no mass, no contact -->
      <geom name="drag_ellipsoid" type="ellipsoid" size="0.431457 0.280347 0.320186" mass="0"
            rgba="0 0 0 0" group="5" fluidshape="ellipsoid" fluidcoef="0.5 0 0 0 0"
            contype="0" conaffinity="0"/>
      <!-- visual hull only (no mass, no fluid forces, no contact): the BlueROV2 frame,
           0.457 x 0.338 x 0.254 m (the vertical thrusters of the Heavy kit sit outside it) -->
      <geom name="hull" type="box" size="0.2285 0.169 0.127" mass="0" rgba="0.15 0.35 0.8 0.5"
            contype="0" conaffinity="0"/>
      <!-- centre of buoyancy (0, 0, -0.01) m: 1 cm above the CG [vB-A1] -->
      <site name="cb" pos="0 0 -0.01" size="0.015" rgba="0.2 0.8 0.2 1"/>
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
      <!-- thrusters [vB-A1] recipe with its typo fixed (beta_3 printed 3 pi/4, the symmetric
           layout and the table's own wrench figures need 3 pi/2): horizontal 1-4 at
           R_z(alpha) (0.156, 0.111, 0.085), alpha = (0, 5.05, 1.91, pi) rad; vertical 5-8 at
           R_z(gamma) (0.12, 0.218, 0), gamma = (0, 4.15, 1.01, pi) rad; rounded to mm.
           Sites are unrotated (site frame = body frame). -->
      <site name="thruster1" class="t200" pos="0.156 0.111 0.085"/>
      <site name="thruster2" class="t200" pos="0.156 -0.110 0.085"/>
      <site name="thruster3" class="t200" pos="-0.157 0.110 0.085"/>
      <site name="thruster4" class="t200" pos="-0.156 -0.111 0.085"/>
      <site name="thruster5" class="t200" pos="0.12 0.218 0"/>
      <site name="thruster6" class="t200" pos="0.12 -0.218 0"/>
      <site name="thruster7" class="t200" pos="-0.12 0.218 0"/>
      <site name="thruster8" class="t200" pos="-0.12 -0.218 0"/>
    </body>
  </worldbody>

  <!-- thrust symmetric +-30.4 N at full input [vB-A1] (their eq. 18 at V = +-1); ctrl = thrust
       in N (gain 1). First-order lag dynprm 0.029 s: the first-moment equivalent of their
       identified thruster dynamics eq. 19, K(s) = (6136 s + 108700)/(s^3 + 89 s^2 + 9258 s +
       108700) (unity DC gain, 63 % at ~20 ms). Directions: R_z(beta) (1/sqrt2, -1/sqrt2, 0),
       beta = (0, pi/2, 3 pi/2, pi) for 1-4; (0, 0, -1) for 5-8 (a positive command pushes up).
       0.7071067811865476 = 1/sqrt(2). -->
  <actuator>
    <general name="thruster1" site="thruster1" gear="0.7071067811865476 -0.7071067811865476 0 0 0 0"
             ctrlrange="-30.4 30.4" gainprm="1" biastype="none" dyntype="filterexact" dynprm="0.029"/>
    <general name="thruster2" site="thruster2" gear="0.7071067811865476 0.7071067811865476 0 0 0 0"
             ctrlrange="-30.4 30.4" gainprm="1" biastype="none" dyntype="filterexact" dynprm="0.029"/>
    <general name="thruster3" site="thruster3" gear="-0.7071067811865476 -0.7071067811865476 0 0 0 0"
             ctrlrange="-30.4 30.4" gainprm="1" biastype="none" dyntype="filterexact" dynprm="0.029"/>
    <general name="thruster4" site="thruster4" gear="-0.7071067811865476 0.7071067811865476 0 0 0 0"
             ctrlrange="-30.4 30.4" gainprm="1" biastype="none" dyntype="filterexact" dynprm="0.029"/>
    <general name="thruster5" site="thruster5" gear="0 0 -1 0 0 0"
             ctrlrange="-30.4 30.4" gainprm="1" biastype="none" dyntype="filterexact" dynprm="0.029"/>
    <general name="thruster6" site="thruster6" gear="0 0 -1 0 0 0"
             ctrlrange="-30.4 30.4" gainprm="1" biastype="none" dyntype="filterexact" dynprm="0.029"/>
    <general name="thruster7" site="thruster7" gear="0 0 -1 0 0 0"
             ctrlrange="-30.4 30.4" gainprm="1" biastype="none" dyntype="filterexact" dynprm="0.029"/>
    <general name="thruster8" site="thruster8" gear="0 0 -1 0 0 0"
             ctrlrange="-30.4 30.4" gainprm="1" biastype="none" dyntype="filterexact" dynprm="0.029"/>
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
