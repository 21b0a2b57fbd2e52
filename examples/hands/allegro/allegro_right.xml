<!-- The Allegro Hand (Wonik Robotics), right hand: the four fingers' kinematics and inertias
     as numbers, written for tripfinger (examples/hands/allegro/NOTE.md says where each comes
     from). No meshes, no actuators: the hand file adds what the model needs. -->
<mujoco model="allegro_right">
  <compiler angle="radian" autolimits="true"/>
  <worldbody>
    <body name="palm">
      <inertial pos="0 0 0" mass="0.4154" fullinertia="0.00208916 0.00182848 0.000482459 -3.63457e-06 0.000223277 -1.75634e-05"/>
      <body name="ff_base" pos="0 0.0435 -0.001542" quat="0.999048221583 -0.0436193873405 0 0">
        <joint name="ffj0" axis="0 0 1" range="-0.47 0.47"/>
        <inertial pos="0 0 0" mass="0.0119" fullinertia="1.95377e-06 1.17908e-06 1.49673e-06 3.03372e-09 8.92323e-08 -3.7069e-08"/>
        <body name="ff_proximal" pos="0 0 0.0164">
          <joint name="ffj1" axis="0 1 0" range="-0.196 1.61"/>
          <inertial pos="0 0 0" mass="0.065" fullinertia="7.19218e-05 7.4377e-05 5.40622e-06 0 0 7.32186e-07"/>
          <body name="ff_medial" pos="0 0 0.054">
            <joint name="ffj2" axis="0 1 0" range="-0.174 1.709"/>
            <inertial pos="0 0 0" mass="0.0355" fullinertia="3.16925e-05 3.10516e-05 3.20319e-06 1.07094e-09 -4.91273e-09 3.87549e-08"/>
            <body name="ff_distal" pos="0 0 0.0384">
              <joint name="ffj3" axis="0 1 0" range="-0.227 1.618"/>
              <inertial pos="0 0 0" mass="0.0096" fullinertia="2.13975e-06 1.52036e-06 1.20271e-06 1.59554e-09 -7.47528e-09 -9.89336e-09"/>
              <body name="ff_tip" pos="0 0 0.0267">
                <inertial pos="0 0 0" mass="0.0168" fullinertia="1.19599e-05 1.19598e-05 1.10345e-06 0 0 0"/>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="mf_base" pos="0 0 0.0007" quat="1 0 0 0">
        <joint name="mfj0" axis="0 0 1" range="-0.47 0.47"/>
        <inertial pos="0 0 0" mass="0.0119" fullinertia="1.95377e-06 1.17908e-06 1.49673e-06 3.03372e-09 8.92323e-08 -3.7069e-08"/>
        <body name="mf_proximal" pos="0 0 0.0164">
          <joint name="mfj1" axis="0 1 0" range="-0.196 1.61"/>
          <inertial pos="0 0 0" mass="0.065" fullinertia="7.19218e-05 7.4377e-05 5.40622e-06 0 0 7.32186e-07"/>
          <body name="mf_medial" pos="0 0 0.054">
            <joint name="mfj2" axis="0 1 0" range="-0.174 1.709"/>
            <inertial pos="0 0 0" mass="0.0355" fullinertia="3.16925e-05 3.10516e-05 3.20319e-06 1.07094e-09 -4.91273e-09 3.87549e-08"/>
            <body name="mf_distal" pos="0 0 0.0384">
              <joint name="mfj3" axis="0 1 0" range="-0.227 1.618"/>
              <inertial pos="0 0 0" mass="0.0096" fullinertia="2.13975e-06 1.52036e-06 1.20271e-06 1.59554e-09 -7.47528e-09 -9.89336e-09"/>
              <body name="mf_tip" pos="0 0 0.0267">
                <inertial pos="0 0 0" mass="0.0168" fullinertia="1.19599e-05 1.19598e-05 1.10345e-06 0 0 0"/>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="rf_base" pos="0 -0.0435 -0.001542" quat="0.999048221583 0.0436193873405 0 0">
        <joint name="rfj0" axis="0 0 1" range="-0.47 0.47"/>
        <inertial pos="0 0 0" mass="0.0119" fullinertia="1.95377e-06 1.17908e-06 1.49673e-06 3.03372e-09 8.92323e-08 -3.7069e-08"/>
        <body name="rf_proximal" pos="0 0 0.0164">
          <joint name="rfj1" axis="0 1 0" range="-0.196 1.61"/>
          <inertial pos="0 0 0" mass="0.065" fullinertia="7.19218e-05 7.4377e-05 5.40622e-06 0 0 7.32186e-07"/>
          <body name="rf_medial" pos="0 0 0.054">
            <joint name="rfj2" axis="0 1 0" range="-0.174 1.709"/>
            <inertial pos="0 0 0" mass="0.0355" fullinertia="3.16925e-05 3.10516e-05 3.20319e-06 1.07094e-09 -4.91273e-09 3.87549e-08"/>
            <body name="rf_distal" pos="0 0 0.0384">
              <joint name="rfj3" axis="0 1 0" range="-0.227 1.618"/>
              <inertial pos="0 0 0" mass="0.0096" fullinertia="2.13975e-06 1.52036e-06 1.20271e-06 1.59554e-09 -7.47528e-09 -9.89336e-09"/>
              <body name="rf_tip" pos="0 0 0.0267">
                <inertial pos="0 0 0" mass="0.0168" fullinertia="1.19599e-05 1.19598e-05 1.10345e-06 0 0 0"/>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="th_base" pos="-0.0182 0.019333 -0.045987" quat="0.477714417568 -0.521333804015 -0.521333804481 -0.477714417141">
        <joint name="thj0" axis="-1 0 0" range="0.263 1.396"/>
        <inertial pos="0 0 0" mass="0.0176" fullinertia="8.13883e-06 1.31421e-05 1.00171e-05 2.55226e-06 3.89933e-06 -1.46267e-06"/>
        <body name="th_proximal" pos="-0.027 0.005 0.0399">
          <joint name="thj1" axis="0 0 1" range="-0.105 1.163"/>
          <inertial pos="0 0 0" mass="0.0119" fullinertia="1.9263e-06 1.15276e-06 1.4957e-06 3.05433e-09 8.86582e-08 -3.64521e-08"/>
          <body name="th_medial" pos="0 0 0.0177">
            <joint name="thj2" axis="0 1 0" range="-0.189 1.644"/>
            <inertial pos="0 0 0" mass="0.038" fullinertia="3.67044e-05 3.54042e-05 3.63275e-06 1.02277e-09 1.4854e-07 -3.67203e-08"/>
            <body name="th_distal" pos="0 0 0.0514">
              <joint name="thj3" axis="0 1 0" range="-0.162 1.719"/>
              <inertial pos="0 0 0" mass="0.0388" fullinertia="4.30919e-05 3.85425e-05 1.72974e-05 0 0 -3.0146e-08"/>
              <body name="th_tip" pos="0 0 0.0423">
                <inertial pos="0 0 0" mass="0.0168" fullinertia="1.19599e-05 1.19598e-05 1.10345e-06 0 0 0"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
