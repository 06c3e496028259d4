<!--
  A six-joint anthropomorphic arm for bmc's tests (illustrative values): base yaw about z,
  shoulder and elbow pitch about y, a wrist of roll (x), pitch (y) and roll (x). Gravity -9.81
  m/s² along z acts on the pitch joints. Centres of mass off the axes and full inertia tensors, so
  no parameter vanishes by symmetry; joint damping, frictionloss and armature on every joint.
-->
<mujoco model="arm6">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81" solver="Newton" tolerance="1e-10"
          iterations="50">
    <flag contact="disable"/>
  </option>
  <default>
    <geom type="capsule" size="0.03" contype="0" conaffinity="0"/>
    <joint type="hinge" limited="false"/>
  </default>
  <worldbody>
    <body name="base_link" pos="0 0 0">
      <joint name="j1" axis="0 0 1" damping="2.0" frictionloss="1.0" armature="0.40"/>
      <inertial pos="0.01 0.005 0.10" mass="3.0" fullinertia="0.020 0.021 0.008 0.001 0.0005 0.0008"/>
      <geom fromto="0 0 0 0 0 0.2"/>
      <body name="upper_arm" pos="0 0 0.2">
        <joint name="j2" axis="0 1 0" damping="1.5" frictionloss="0.8" armature="0.35"/>
        <inertial pos="0.15 0.01 0.005" mass="2.5" fullinertia="0.004 0.030 0.029 0.0004 0.0006 0.0002"/>
        <geom fromto="0 0 0 0.3 0 0"/>
        <body name="forearm" pos="0.3 0 0">
          <joint name="j3" axis="0 1 0" damping="1.0" frictionloss="0.6" armature="0.15"/>
          <inertial pos="0.12 -0.008 0.01" mass="1.5" fullinertia="0.002 0.012 0.0115 -0.0002 0.0003 0.0001"/>
          <geom fromto="0 0 0 0.25 0 0"/>
          <body name="wrist1" pos="0.25 0 0">
            <joint name="j4" axis="1 0 0" damping="0.3" frictionloss="0.2" armature="0.03"/>
            <inertial pos="0.03 0.004 0.003" mass="0.6" fullinertia="0.0008 0.0009 0.0007 0.00005 0.00003 0.00002"/>
            <geom fromto="0 0 0 0.06 0 0"/>
            <body name="wrist2" pos="0.06 0 0">
              <joint name="j5" axis="0 1 0" damping="0.2" frictionloss="0.15" armature="0.02"/>
              <inertial pos="0.025 0.003 -0.004" mass="0.4" fullinertia="0.0004 0.0005 0.0004 0.00002 0.00001 0.00002"/>
              <geom fromto="0 0 0 0.05 0 0"/>
              <body name="flange" pos="0.05 0 0">
                <joint name="j6" axis="1 0 0" damping="0.1" frictionloss="0.1" armature="0.01"/>
                <inertial pos="0.02 0.006 0.004" mass="0.2" fullinertia="0.00015 0.0002 0.00018 0.00001 0.000005 0.000008"/>
                <geom fromto="0 0 0 0.04 0 0"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
