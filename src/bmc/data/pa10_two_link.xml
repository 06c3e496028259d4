<!--
  The PA-10-like two-joint arm of bmc (docs/plants.md), laid in a horizontal plane.

  Illustrative values: masses and centres of mass follow a public PA-10 model, link inertias are
  those of uniform rods, friction values are assumed; they equal bmc.plants.two_link.TwoLinkArm's
  defaults. Both joints turn about z, so gravity (switched off) would not act on them anyway.

  Per joint: damping = viscous friction d (N·m·s/rad), frictionloss = Coulomb friction rho (N·m,
  realised by MuJoCo as a soft dry-friction constraint, not rho·sgn(v)), armature = reflected rotor
  inertia (kg·m²). Each link's inertia about its centre of mass is explicit: about z the link's
  value, about y the same, about x a small positive value (a rod along x), which satisfies
  MuJoCo's triangle inequality; only the z value enters planar motion.
-->
<mujoco model="pa10_two_link">
  <compiler angle="radian" autolimits="true"/>
  <!-- RK4 with one 1 ms physics step per 1 kHz control period: within 1e-7 rad of a 30-fold
       finer step over the paper's motions with frictionloss on, within 1e-12 rad without it.
       Newton's method solves the two frictionloss constraints exactly in a few iterations; the
       tight tolerance keeps the solver's residue out of the comparison with the analytic arm.
       solreffriction / solimpfriction keep MuJoCo's defaults (20 ms, impedance 0.9). -->
  <option timestep="0.001" integrator="RK4" gravity="0 0 0" solver="Newton" tolerance="1e-10"
          iterations="50">
    <!-- Nothing touches anything: skip collision detection. -->
    <flag contact="disable"/>
  </option>

  <default>
    <!-- The links never touch anything: no contacts. -->
    <geom type="capsule" size="0.04" contype="0" conaffinity="0" rgba="0.8 0.8 0.85 1"/>
    <joint type="hinge" axis="0 0 1" limited="false"/>
    <motor gear="1" ctrllimited="false" forcelimited="false"/>
  </default>

  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <body name="link1" pos="0 0 0">
      <joint name="joint1" damping="3.0" frictionloss="3.0" armature="0.75"/>
      <inertial pos="0.151 0 0" mass="11.92" diaginertia="0.01 0.20 0.20"/>
      <geom name="link1" fromto="0 0 0 0.45 0 0"/>
      <body name="link2" pos="0.45 0 0">
        <joint name="joint2" damping="1.0" frictionloss="1.2" armature="0.2125"/>
        <inertial pos="0.230 0 0" mass="9.46" diaginertia="0.01 0.18 0.18"/>
        <geom name="link2" fromto="0 0 0 0.48 0 0"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="motor1" joint="joint1"/>
    <motor name="motor2" joint="joint2"/>
  </actuator>
</mujoco>
