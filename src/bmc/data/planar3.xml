<!--
  A three-joint planar arm for bmc's n-joint examples (illustrative values, not a product).

  The joints turn about y and the links lie along x, so the arm moves in the vertical x-z plane and
  gravity (-9.81 m/s² along z) acts on every joint; MujocoPlant(gravity=False) takes it away, which
  makes the arm a horizontal one. Centres of mass sit off the link axes and the inertias are full
  tensors, so no parameter vanishes by symmetry.

  Per joint: damping = viscous friction (N·m·s/rad), frictionloss = Coulomb friction (N·m, MuJoCo's
  soft dry-friction constraint), armature = reflected rotor inertia (kg·m²).
-->
<mujoco model="planar3">
  <compiler angle="radian" autolimits="true"/>
  <!-- As the two-joint arm: RK4, one 1 ms step per 1 kHz control period, Newton's method solving
       the frictionloss constraints tightly; nothing touches anything. -->
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81" solver="Newton" tolerance="1e-10"
          iterations="50">
    <flag contact="disable"/>
  </option>

  <default>
    <geom type="capsule" size="0.03" contype="0" conaffinity="0" rgba="0.8 0.8 0.85 1"/>
    <joint type="hinge" axis="0 1 0" limited="false"/>
    <motor gear="1" ctrllimited="false" forcelimited="false"/>
  </default>

  <worldbody>
    <light pos="0 -3 1" dir="0 1 0"/>
    <body name="link1" pos="0 0 0">
      <joint name="joint1" damping="1.5" frictionloss="1.5" armature="0.30"/>
      <inertial pos="0.15 0.005 0.01" mass="2.0"
                fullinertia="0.0040 0.0250 0.0240 0.0004 0.0008 0.0002"/>
      <geom name="link1" fromto="0 0 0 0.30 0 0"/>
      <body name="link2" pos="0.30 0 0">
        <joint name="joint2" damping="0.8" frictionloss="0.8" armature="0.12"/>
        <inertial pos="0.12 -0.005 0.008" mass="1.2"
                  fullinertia="0.0020 0.0100 0.0095 -0.0003 0.0004 0.0001"/>
        <geom name="link2" fromto="0 0 0 0.25 0 0"/>
        <body name="link3" pos="0.25 0 0">
          <joint name="joint3" damping="0.4" frictionloss="0.4" armature="0.05"/>
          <inertial pos="0.09 0.004 -0.006" mass="0.6"
                    fullinertia="0.0008 0.0030 0.0028 0.0001 -0.0002 0.00005"/>
          <geom name="link3" fromto="0 0 0 0.20 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <motor name="motor1" joint="joint1"/>
    <motor name="motor2" joint="joint2"/>
    <motor name="motor3" joint="joint3"/>
  </actuator>
</mujoco>
