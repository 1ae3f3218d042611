<mujoco model="lola">
  <!-- Lola-like biped (TUM humanoid Lola): robot only, no floor or lights. See README.md for the
       source of every dimension, mass and limit, and the sign convention of each joint axis. -->
  <compiler angle="degree" autolimits="true"/>

  <option timestep="0.001" integrator="implicitfast"/>

  <default>
    <default class="lola">
      <geom contype="0" conaffinity="0"/>
      <site group="4" rgba="1 0.3 0.3 1"/>
    <default class="pelvis_yaw">
      <joint axis="0 0 1" armature="0.1" damping="1.0"/>
      <position kp="3000" kv="60" forcerange="-60 60" inheritrange="1"/>
    </default>
    <default class="pelvis_roll">
      <joint axis="1 0 0" armature="0.1" damping="1.0"/>
      <position kp="4000" kv="80" forcerange="-80 80" inheritrange="1"/>
    </default>
    <default class="hip_yaw">
      <joint axis="0 0 1" armature="0.05" damping="1.0"/>
      <position kp="3000" kv="40" forcerange="-40 40" inheritrange="1"/>
    </default>
    <default class="hip_roll">
      <joint axis="1 0 0" armature="0.1" damping="1.0"/>
      <position kp="5000" kv="80" forcerange="-120 120" inheritrange="1"/>
    </default>
    <default class="hip_pitch">
      <joint axis="0 1 0" armature="0.2" damping="1.0"/>
      <position kp="5000" kv="80" forcerange="-150 150" inheritrange="1"/>
    </default>
    <default class="knee">
      <joint axis="0 1 0" armature="0.2" damping="1.0"/>
      <position kp="6000" kv="90" forcerange="-180 180" inheritrange="1"/>
    </default>
    <default class="ankle_roll">
      <joint axis="1 0 0" armature="0.05" damping="1.0"/>
      <position kp="3000" kv="40" forcerange="-80 80" inheritrange="1"/>
    </default>
    <default class="ankle_pitch">
      <joint axis="0 1 0" armature="0.1" damping="1.0"/>
      <position kp="4000" kv="60" forcerange="-150 150" inheritrange="1"/>
    </default>
    <default class="toe">
      <joint axis="0 1 0" armature="0.01" damping="0.2"/>
      <position kp="400" kv="4" forcerange="-30 30" inheritrange="1"/>
    </default>
    <default class="shoulder_pitch">
      <joint axis="0 1 0" armature="0.02" damping="0.5"/>
      <position kp="600" kv="12" forcerange="-30 30" inheritrange="1"/>
    </default>
    <default class="shoulder_roll">
      <joint axis="1 0 0" armature="0.02" damping="0.5"/>
      <position kp="600" kv="12" forcerange="-20 20" inheritrange="1"/>
    </default>
    <default class="elbow">
      <joint axis="0 1 0" armature="0.02" damping="0.5"/>
      <position kp="400" kv="8" forcerange="-15 15" inheritrange="1"/>
    </default>
    <default class="head_pan">
      <joint axis="0 0 1" armature="0.005" damping="0.1"/>
      <position kp="100" kv="2" forcerange="-5 5" inheritrange="1"/>
    </default>
    <default class="head_tilt">
      <joint axis="0 1 0" armature="0.005" damping="0.1"/>
      <position kp="100" kv="2" forcerange="-5 5" inheritrange="1"/>
    </default>
      <default class="visual">
        <geom type="capsule" contype="0" conaffinity="0" group="2" density="0"/>
      </default>
      <default class="collision">
        <!-- contype 2 / conaffinity 1: collides with the terrain (contype 1), never with itself. -->
        <geom contype="2" conaffinity="1" group="3" density="0" rgba="0.6 0.6 0.9 0.4"/>
        <default class="foot_collision">
          <geom type="box" friction="1.0 0.02 0.002" solref="0.004 1" priority="1" condim="3"/>
        </default>
      </default>
    </default>
  </default>

  <asset>
    <material name="shell" rgba="0.82 0.84 0.86 1"/>
    <material name="link" rgba="0.55 0.58 0.62 1"/>
    <material name="drive" rgba="0.20 0.22 0.25 1"/>
    <material name="foot" rgba="0.15 0.15 0.15 1"/>
  </asset>

  <worldbody>
    <body name="upper_body" childclass="lola" pos="0 0 1.06">
      <freejoint name="floating_base"/>
      <inertial pos="0 0 0.20" mass="27.0" diaginertia="0.731 0.596 0.416"/>
      <geom class="visual" type="box" pos="0 0 0.24" size="0.125 0.175 0.225" material="shell"/>
      <geom name="upper_body_collision" class="collision" type="box" pos="0 0 0.24" size="0.125 0.175 0.225"/>
      <geom class="visual" type="cylinder" fromto="0 0 0.46 0 0 0.65" size="0.035" material="drive"/>
      <site name="imu" pos="0 0 0.20" size="0.015"/>
      <site name="torso_point" pos="0.009 0 0.103" size="0.02" rgba="1 0.8 0 1"/>
      <body name="pelvis_yaw_link">
        <inertial pos="0 0 -0.03" mass="0.5" diaginertia="0.0008 0.0008 0.0008"/>
        <joint name="pelvis_yaw" class="pelvis_yaw" range="-19.4 19.4"/>
        <geom class="visual" type="cylinder" size="0.05 0.03" pos="0 0 -0.02" material="drive"/>
        <body name="pelvis">
          <inertial pos="0 0 -0.07" mass="5.5" diaginertia="0.0516 0.0286 0.0596"/>
          <joint name="pelvis_roll" class="pelvis_roll" range="-15.1 14.7"/>
          <geom class="visual" type="box" pos="0 0 -0.07" size="0.10 0.15 0.06" material="shell"/>
          <geom name="pelvis_collision" class="collision" type="box" pos="0 0 -0.07" size="0.10 0.15 0.06"/>
          <site name="right_hip" pos="0 -0.09 -0.10" size="0.012"/>
          <site name="left_hip" pos="0 0.09 -0.10" size="0.012"/>

          <body name="right_hip_yaw_link" pos="0 -0.09 -0.10">
            <inertial pos="0 0 0.03" mass="0.5" diaginertia="0.0006 0.0006 0.0006"/>
            <joint name="right_hip_yaw" class="hip_yaw" range="-26.1 24.7"/>
            <geom class="visual" type="cylinder" size="0.045 0.03" pos="0 0 0.03" material="drive"/>
            <body name="right_hip_roll_link">
              <inertial pos="0 0 0" mass="0.5" diaginertia="0.0006 0.0006 0.0006"/>
              <joint name="right_hip_roll" class="hip_roll" range="-40.4 34.5"/>
              <geom class="visual" type="cylinder" size="0.045 0.04" euler="0 90 0" material="drive"/>
              <body name="right_thigh">
                <inertial pos="0 0 -0.15" mass="4.5" diaginertia="0.0767 0.0767 0.0081"/>
                <joint name="right_hip_pitch" class="hip_pitch" range="-92.0 44.9"/>
                <geom class="visual" type="capsule" fromto="0 0 -0.03 0 0 -0.41" size="0.06" material="link"/>
                <geom name="right_thigh_collision" class="collision" type="capsule" fromto="0 0 -0.06 0 0 -0.38" size="0.055"/>
                <body name="right_shank" pos="0 0 -0.44">
                  <inertial pos="0 0 -0.15" mass="2.8" diaginertia="0.047 0.047 0.0035"/>
                  <joint name="right_knee" class="knee" range="-4.5 120.0"/>
                  <geom class="visual" type="cylinder" size="0.05 0.03" euler="90 0 0" material="drive"/>
                  <geom class="visual" type="capsule" fromto="0 0 -0.03 0 0 -0.40" size="0.05" material="link"/>
                  <geom name="right_shank_collision" class="collision" type="capsule" fromto="0 0 -0.06 0 0 -0.36" size="0.045"/>
                  <body name="right_ankle_roll_link" pos="0 0 -0.44">
                    <inertial pos="0 0 0" mass="1.2" diaginertia="0.0015 0.0015 0.0015"/>
                    <joint name="right_ankle_roll" class="ankle_roll" range="-23.5 23.9"/>
                    <geom class="visual" type="sphere" size="0.035" material="drive"/>
                    <body name="right_foot">
                      <inertial pos="0.035 0 -0.06" mass="0.35" diaginertia="0.000645 0.001126 0.001625"/>
                      <joint name="right_ankle_pitch" class="ankle_pitch" range="-49.0 43.8"/>
                      <geom class="visual" type="box" pos="0.035 0 -0.055" size="0.095 0.07 0.025" material="foot"/>
                      <geom name="right_foot_collision" class="foot_collision" type="box" pos="0.035 0 -0.055" size="0.095 0.07 0.025"/>
                      <site name="right_ankle" pos="0 0 0" size="0.01"/>
                      <site name="right_sole" pos="0 0 -0.08" size="0.01"/>
                      <body name="right_toe" pos="0.13 0 -0.08">
                        <inertial pos="0.035 0 0.015" mass="0.15" diaginertia="0.00026 0.00007 0.00031"/>
                        <joint name="right_toe" class="toe" range="-49.5 14.3"/>
                        <geom class="visual" type="box" pos="0.035 0 0.015" size="0.035 0.07 0.015" material="foot"/>
                        <geom name="right_toe_collision" class="foot_collision" type="box" pos="0.035 0 0.015" size="0.035 0.07 0.015"/>
                        <site name="right_toe_axis" pos="0 0 0" size="0.01"/>
                        <site name="right_toe_tip" pos="0.07 0 0" size="0.01"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>

          <body name="left_hip_yaw_link" pos="0 0.09 -0.10">
            <inertial pos="0 0 0.03" mass="0.5" diaginertia="0.0006 0.0006 0.0006"/>
            <joint name="left_hip_yaw" class="hip_yaw" range="-24.3 25.7"/>
            <geom class="visual" type="cylinder" size="0.045 0.03" pos="0 0 0.03" material="drive"/>
            <body name="left_hip_roll_link">
              <inertial pos="0 0 0" mass="0.5" diaginertia="0.0006 0.0006 0.0006"/>
              <joint name="left_hip_roll" class="hip_roll" range="-31.3 38.1"/>
              <geom class="visual" type="cylinder" size="0.045 0.04" euler="0 90 0" material="drive"/>
              <body name="left_thigh">
                <inertial pos="0 0 -0.15" mass="4.5" diaginertia="0.0767 0.0767 0.0081"/>
                <joint name="left_hip_pitch" class="hip_pitch" range="-91.3 44.0"/>
                <geom class="visual" type="capsule" fromto="0 0 -0.03 0 0 -0.41" size="0.06" material="link"/>
                <geom name="left_thigh_collision" class="collision" type="capsule" fromto="0 0 -0.06 0 0 -0.38" size="0.055"/>
                <body name="left_shank" pos="0 0 -0.44">
                  <inertial pos="0 0 -0.15" mass="2.8" diaginertia="0.047 0.047 0.0035"/>
                  <joint name="left_knee" class="knee" range="-4.4 119.5"/>
                  <geom class="visual" type="cylinder" size="0.05 0.03" euler="90 0 0" material="drive"/>
                  <geom class="visual" type="capsule" fromto="0 0 -0.03 0 0 -0.40" size="0.05" material="link"/>
                  <geom name="left_shank_collision" class="collision" type="capsule" fromto="0 0 -0.06 0 0 -0.36" size="0.045"/>
                  <body name="left_ankle_roll_link" pos="0 0 -0.44">
                    <inertial pos="0 0 0" mass="1.2" diaginertia="0.0015 0.0015 0.0015"/>
                    <joint name="left_ankle_roll" class="ankle_roll" range="-23.0 24.5"/>
                    <geom class="visual" type="sphere" size="0.035" material="drive"/>
                    <body name="left_foot">
                      <inertial pos="0.035 0 -0.06" mass="0.35" diaginertia="0.000645 0.001126 0.001625"/>
                      <joint name="left_ankle_pitch" class="ankle_pitch" range="-48.0 44.0"/>
                      <geom class="visual" type="box" pos="0.035 0 -0.055" size="0.095 0.07 0.025" material="foot"/>
                      <geom name="left_foot_collision" class="foot_collision" type="box" pos="0.035 0 -0.055" size="0.095 0.07 0.025"/>
                      <site name="left_ankle" pos="0 0 0" size="0.01"/>
                      <site name="left_sole" pos="0 0 -0.08" size="0.01"/>
                      <body name="left_toe" pos="0.13 0 -0.08">
                        <inertial pos="0.035 0 0.015" mass="0.15" diaginertia="0.00026 0.00007 0.00031"/>
                        <joint name="left_toe" class="toe" range="-48.8 15.8"/>
                        <geom class="visual" type="box" pos="0.035 0 0.015" size="0.035 0.07 0.015" material="foot"/>
                        <geom name="left_toe_collision" class="foot_collision" type="box" pos="0.035 0 0.015" size="0.035 0.07 0.015"/>
                        <site name="left_toe_axis" pos="0 0 0" size="0.01"/>
                        <site name="left_toe_tip" pos="0.07 0 0" size="0.01"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>

        </body>
      </body>

      <body name="right_shoulder_link" pos="0 -0.2 0.45">
        <inertial pos="0 0 0" mass="0.1" diaginertia="0.0001 0.0001 0.0001"/>
        <joint name="right_shoulder_pitch" class="shoulder_pitch" range="-170 60"/>
        <geom class="visual" type="sphere" size="0.05" material="drive"/>
      <body name="right_upper_arm">
        <inertial pos="0 0 -0.12" mass="1.5" diaginertia="0.0118 0.0118 0.0012"/>
        <joint name="right_shoulder_roll" class="shoulder_roll" range="-120 1.5"/>
        <geom class="visual" type="capsule" fromto="0 0 -0.03 0 0 -0.27" size="0.04" material="link"/>
        <geom name="right_upper_arm_collision" class="collision" type="capsule" fromto="0 0 -0.06 0 0 -0.26" size="0.04"/>
        <body name="right_forearm" pos="0 0 -0.30">
          <inertial pos="0 0 -0.12" mass="0.9" diaginertia="0.0062 0.0062 0.0006"/>
          <joint name="right_elbow" class="elbow" range="-120 5"/>
          <geom class="visual" type="capsule" fromto="0 0 0 0 0 -0.25" size="0.035" material="link"/>
          <geom name="right_forearm_collision" class="collision" type="capsule" fromto="0 0 -0.04 0 0 -0.25" size="0.035"/>
        </body>
      </body>
      </body>

      <body name="left_shoulder_link" pos="0 0.2 0.45">
        <inertial pos="0 0 0" mass="0.1" diaginertia="0.0001 0.0001 0.0001"/>
        <joint name="left_shoulder_pitch" class="shoulder_pitch" range="-170 60"/>
        <geom class="visual" type="sphere" size="0.05" material="drive"/>
      <body name="left_upper_arm">
        <inertial pos="0 0 -0.12" mass="1.5" diaginertia="0.0118 0.0118 0.0012"/>
        <joint name="left_shoulder_roll" class="shoulder_roll" range="-1.5 120"/>
        <geom class="visual" type="capsule" fromto="0 0 -0.03 0 0 -0.27" size="0.04" material="link"/>
        <geom name="left_upper_arm_collision" class="collision" type="capsule" fromto="0 0 -0.06 0 0 -0.26" size="0.04"/>
        <body name="left_forearm" pos="0 0 -0.30">
          <inertial pos="0 0 -0.12" mass="0.9" diaginertia="0.0062 0.0062 0.0006"/>
          <joint name="left_elbow" class="elbow" range="-120 5"/>
          <geom class="visual" type="capsule" fromto="0 0 0 0 0 -0.25" size="0.035" material="link"/>
          <geom name="left_forearm_collision" class="collision" type="capsule" fromto="0 0 -0.04 0 0 -0.25" size="0.035"/>
        </body>
      </body>
      </body>


      <body name="head_pan_link" pos="0 0 0.65">
        <inertial pos="0 0 0.02" mass="0.2" diaginertia="0.0002 0.0002 0.0002"/>
        <joint name="head_pan" class="head_pan" range="-113 113"/>
        <geom class="visual" type="cylinder" size="0.03 0.02" pos="0 0 0.02" material="drive"/>
        <body name="head" pos="0 0 0.05">
          <inertial pos="0.02 0 0.06" mass="1.8" diaginertia="0.0094 0.0068 0.0094"/>
          <joint name="head_tilt" class="head_tilt" range="-51 11"/>
          <geom class="visual" type="box" pos="0.02 0 0.07" size="0.075 0.10 0.075" material="shell"/>
          <geom name="head_collision" class="collision" type="box" pos="0.02 0 0.07" size="0.075 0.10 0.075"/>
          <site name="camera" pos="0.095 0 0.08" size="0.01"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="pelvis_yaw" class="pelvis_yaw" joint="pelvis_yaw"/>
    <position name="pelvis_roll" class="pelvis_roll" joint="pelvis_roll"/>
    <position name="right_hip_yaw" class="hip_yaw" joint="right_hip_yaw"/>
    <position name="right_hip_roll" class="hip_roll" joint="right_hip_roll"/>
    <position name="right_hip_pitch" class="hip_pitch" joint="right_hip_pitch"/>
    <position name="right_knee" class="knee" joint="right_knee"/>
    <position name="right_ankle_roll" class="ankle_roll" joint="right_ankle_roll"/>
    <position name="right_ankle_pitch" class="ankle_pitch" joint="right_ankle_pitch"/>
    <position name="right_toe" class="toe" joint="right_toe"/>
    <position name="left_hip_yaw" class="hip_yaw" joint="left_hip_yaw"/>
    <position name="left_hip_roll" class="hip_roll" joint="left_hip_roll"/>
    <position name="left_hip_pitch" class="hip_pitch" joint="left_hip_pitch"/>
    <position name="left_knee" class="knee" joint="left_knee"/>
    <position name="left_ankle_roll" class="ankle_roll" joint="left_ankle_roll"/>
    <position name="left_ankle_pitch" class="ankle_pitch" joint="left_ankle_pitch"/>
    <position name="left_toe" class="toe" joint="left_toe"/>
    <position name="right_shoulder_pitch" class="shoulder_pitch" joint="right_shoulder_pitch"/>
    <position name="right_shoulder_roll" class="shoulder_roll" joint="right_shoulder_roll"/>
    <position name="right_elbow" class="elbow" joint="right_elbow"/>
    <position name="left_shoulder_pitch" class="shoulder_pitch" joint="left_shoulder_pitch"/>
    <position name="left_shoulder_roll" class="shoulder_roll" joint="left_shoulder_roll"/>
    <position name="left_elbow" class="elbow" joint="left_elbow"/>
    <position name="head_pan" class="head_pan" joint="head_pan"/>
    <position name="head_tilt" class="head_tilt" joint="head_tilt"/>
  </actuator>

  <sensor>
    <framequat name="imu_orientation" objtype="site" objname="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_accel" site="imu"/>
    <force name="right_foot_force" site="right_sole"/>
    <torque name="right_foot_torque" site="right_sole"/>
    <force name="left_foot_force" site="left_sole"/>
    <torque name="left_foot_torque" site="left_sole"/>
    <jointpos name="pelvis_yaw_pos" joint="pelvis_yaw"/>
    <jointpos name="pelvis_roll_pos" joint="pelvis_roll"/>
    <jointpos name="right_hip_yaw_pos" joint="right_hip_yaw"/>
    <jointpos name="right_hip_roll_pos" joint="right_hip_roll"/>
    <jointpos name="right_hip_pitch_pos" joint="right_hip_pitch"/>
    <jointpos name="right_knee_pos" joint="right_knee"/>
    <jointpos name="right_ankle_roll_pos" joint="right_ankle_roll"/>
    <jointpos name="right_ankle_pitch_pos" joint="right_ankle_pitch"/>
    <jointpos name="right_toe_pos" joint="right_toe"/>
    <jointpos name="left_hip_yaw_pos" joint="left_hip_yaw"/>
    <jointpos name="left_hip_roll_pos" joint="left_hip_roll"/>
    <jointpos name="left_hip_pitch_pos" joint="left_hip_pitch"/>
    <jointpos name="left_knee_pos" joint="left_knee"/>
    <jointpos name="left_ankle_roll_pos" joint="left_ankle_roll"/>
    <jointpos name="left_ankle_pitch_pos" joint="left_ankle_pitch"/>
    <jointpos name="left_toe_pos" joint="left_toe"/>
    <jointpos name="right_shoulder_pitch_pos" joint="right_shoulder_pitch"/>
    <jointpos name="right_shoulder_roll_pos" joint="right_shoulder_roll"/>
    <jointpos name="right_elbow_pos" joint="right_elbow"/>
    <jointpos name="left_shoulder_pitch_pos" joint="left_shoulder_pitch"/>
    <jointpos name="left_shoulder_roll_pos" joint="left_shoulder_roll"/>
    <jointpos name="left_elbow_pos" joint="left_elbow"/>
    <jointpos name="head_pan_pos" joint="head_pan"/>
    <jointpos name="head_tilt_pos" joint="head_tilt"/>
    <jointvel name="pelvis_yaw_vel" joint="pelvis_yaw"/>
    <jointvel name="pelvis_roll_vel" joint="pelvis_roll"/>
    <jointvel name="right_hip_yaw_vel" joint="right_hip_yaw"/>
    <jointvel name="right_hip_roll_vel" joint="right_hip_roll"/>
    <jointvel name="right_hip_pitch_vel" joint="right_hip_pitch"/>
    <jointvel name="right_knee_vel" joint="right_knee"/>
    <jointvel name="right_ankle_roll_vel" joint="right_ankle_roll"/>
    <jointvel name="right_ankle_pitch_vel" joint="right_ankle_pitch"/>
    <jointvel name="right_toe_vel" joint="right_toe"/>
    <jointvel name="left_hip_yaw_vel" joint="left_hip_yaw"/>
    <jointvel name="left_hip_roll_vel" joint="left_hip_roll"/>
    <jointvel name="left_hip_pitch_vel" joint="left_hip_pitch"/>
    <jointvel name="left_knee_vel" joint="left_knee"/>
    <jointvel name="left_ankle_roll_vel" joint="left_ankle_roll"/>
    <jointvel name="left_ankle_pitch_vel" joint="left_ankle_pitch"/>
    <jointvel name="left_toe_vel" joint="left_toe"/>
    <jointvel name="right_shoulder_pitch_vel" joint="right_shoulder_pitch"/>
    <jointvel name="right_shoulder_roll_vel" joint="right_shoulder_roll"/>
    <jointvel name="right_elbow_vel" joint="right_elbow"/>
    <jointvel name="left_shoulder_pitch_vel" joint="left_shoulder_pitch"/>
    <jointvel name="left_shoulder_roll_vel" joint="left_shoulder_roll"/>
    <jointvel name="left_elbow_vel" joint="left_elbow"/>
    <jointvel name="head_pan_vel" joint="head_pan"/>
    <jointvel name="head_tilt_vel" joint="head_tilt"/>
  </sensor>

  <keyframe>
    <key name="stand" qpos="0 0 1.030015 1 0 0 0 0 0 0 0 -0.261799 0.523599 0 -0.261799 0 0 0 -0.261799 0.523599 0 -0.261799 0 0 -0.1 -0.3 0 0.1 -0.3 0 0" ctrl="0 0 0 0 -0.261799 0.523599 0 -0.261799 0 0 0 -0.261799 0.523599 0 -0.261799 0 0 -0.1 -0.3 0 0.1 -0.3 0 0"/>
    <key name="zero" qpos="0 0 1.06 1 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
