<?xml version="1.0"?>
<!--
  mecanum-hil MAVLink dialect: the one source of truth for the link between the
  rig and the controller firmware. The build generates the Python module and the
  C headers from this file with pymavlink's mavgen, wire protocol 2.0.
  It includes only MAVLink's minimal.xml (HEARTBEAT, PROTOCOL_VERSION and the
  standard MAV_TYPE / MAV_AUTOPILOT / MAV_STATE enums, so stock clients such as
  mavutil work), never common.xml: the board must not carry its CRC table.
  The build stages minimal.xml from the installed pymavlink next to this file.
  Own messages sit at ids 30180-30185, which no dialect shipped with pymavlink
  uses (so a mavutil client of ardupilotmega or all.xml never misreads them);
  tests/hil/link/test_dialect_ids.py checks that against every XML pymavlink ships.
  Wheel order everywhere: 0 front-left, 1 front-right, 2 rear-left, 3 rear-right.
-->
<mavlink>
  <include>minimal.xml</include>
  <version>3</version>
  <dialect>0</dialect>
  <enums>
    <enum name="HIL_STATUS">
      <description>Bits of HIL_ACTUATOR.status.</description>
      <entry value="1" name="HIL_STATUS_ACTIVE"><description>Controller running on a fresh sensor frame.</description></entry>
      <entry value="2" name="HIL_STATUS_LINK_LOSS"><description>No valid sensor frame for LINK_LOSS_N control periods (firmware/params.toml): torques forced to zero.</description></entry>
      <entry value="4" name="HIL_STATUS_BOUNDARY"><description>Boundary guard active (a ranger sees a wall closer than GUARD_DIST).</description></entry>
      <entry value="8" name="HIL_STATUS_SATURATED"><description>At least one wheel torque was clipped at TAU_MAX.</description></entry>
      <entry value="16" name="HIL_STATUS_OVERRUN"><description>The previous step finished after the next frame arrived.</description></entry>
      <entry value="32" name="HIL_STATUS_RANGES_STALE"><description>No ultrasonic frame within RANGE_TIMEOUT: the guard is disarmed.</description></entry>
      <entry value="64" name="HIL_STATUS_DUTY_SATURATED"><description>At least one wheel's duty is at +-255: the motor cannot give the torque asked for.</description></entry>
      <entry value="128" name="HIL_STATUS_SENSOR_FAULT"><description>Robot board (sensors on pins): a driver reports a fault this step (an encoder channel stuck while the other moves, a ranger that never echoed, the IMU not answering on I2C).</description></entry>
    </enum>
    <enum name="HIL_CONTROLLER">
      <entry value="0" name="HIL_CONTROLLER_H2"><description>H2: Lambda_hat frozen at the nominal parameters.</description></entry>
      <entry value="1" name="HIL_CONTROLLER_AH2"><description>Adaptive H2: Lambda_hat integrated on board.</description></entry>
    </enum>
  </enums>
  <messages>
    <message id="21" name="PARAM_REQUEST_LIST">
      <description>Standard: request all parameters.</description>
      <field type="uint8_t" name="target_system">System ID</field>
      <field type="uint8_t" name="target_component">Component ID</field>
    </message>
    <message id="22" name="PARAM_VALUE">
      <description>Standard: a parameter's value; also the acknowledgement of PARAM_SET.</description>
      <field type="char[16]" name="param_id">Onboard parameter id, NUL-terminated if shorter than 16.</field>
      <field type="float" name="param_value">Onboard parameter value</field>
      <field type="uint8_t" name="param_type">Parameter type (9 = REAL32).</field>
      <field type="uint16_t" name="param_count">Total number of onboard parameters</field>
      <field type="uint16_t" name="param_index">Index of this parameter; 65535 when the set was rejected.</field>
    </message>
    <message id="23" name="PARAM_SET">
      <description>Standard: set a parameter. Answered by PARAM_VALUE with the value in force.</description>
      <field type="uint8_t" name="target_system">System ID</field>
      <field type="uint8_t" name="target_component">Component ID</field>
      <field type="char[16]" name="param_id">Onboard parameter id, NUL-terminated if shorter than 16.</field>
      <field type="float" name="param_value">Onboard parameter value</field>
      <field type="uint8_t" name="param_type">Parameter type (9 = REAL32).</field>
    </message>
    <message id="30180" name="HIL_SENSOR_FRAME">
      <description>Rig to firmware, once per control step: sensors sampled at time_us and the desired trajectory at the same instant. Triggers one control step.</description>
      <field type="uint32_t" name="time_us" units="us">Simulation time of the sample.</field>
      <field type="float[3]" name="desired_pos">Desired pose p_r: x (m), y (m), theta (rad).</field>
      <field type="float[3]" name="desired_vel">Desired velocity p_r': m/s, m/s, rad/s.</field>
      <field type="float[3]" name="desired_acc">Desired acceleration p_r'': m/s^2, m/s^2, rad/s^2.</field>
      <field type="int32_t[4]" name="enc">Cumulative wheel encoder ticks, wheel order FL, FR, RL, RR.</field>
      <field type="int16_t[3]" name="acc">IMU body-frame specific force, 4096 LSB per g (+-8 g).</field>
      <field type="int16_t" name="gyro_z">IMU yaw rate, 262.144 LSB per deg/s (+-125 deg/s).</field>
      <field type="int16_t" name="heading">IMU heading as a binary angle: 65536 LSB per turn (2 pi / 65536 rad per LSB), so it wraps as the int16 does (+pi reads -32768).</field>
      <extensions/>
      <field type="uint16_t" name="battery_mv" units="mV">Motor battery voltage as the board measures it; 0 = not measured (the paper profile: no motors, the firmware commands no duty).</field>
    </message>
    <message id="30181" name="HIL_RANGES">
      <description>Rig to firmware, at the ultrasonic ping rate: the six rangers.</description>
      <field type="uint32_t" name="time_us" units="us">Simulation time of the sample.</field>
      <field type="uint16_t[6]" name="range_mm" units="mm">Ranges, 3 mm resolution; 65535 = no echo.</field>
    </message>
    <message id="30182" name="HIL_ACTUATOR">
      <description>Firmware to rig: the reply to one HIL_SENSOR_FRAME (or, under link loss, one per control period unprompted).</description>
      <field type="uint32_t" name="time_us" units="us">time_us of the sensor frame this answers (board time when unprompted).</field>
      <field type="float[4]" name="torque" units="N.m">Wheel torques FL, FR, RL, RR after saturation.</field>
      <field type="uint32_t" name="step_cycles">Control step (estimate, control, allocate) duration in board cycles (see HIL_FIRMWARE_INFO.cycle_hz).</field>
      <field type="uint8_t" name="frame_seq">MAVLink sequence number of the sensor frame this answers.</field>
      <field type="uint8_t" name="status" enum="HIL_STATUS" display="bitmask">HIL_STATUS bits.</field>
      <field type="uint8_t" name="mode" enum="HIL_CONTROLLER">Controller in force.</field>
      <extensions/>
      <field type="int16_t[4]" name="duty">Signed PWM duty per wheel FL, FR, RL, RR, -255..255 (analogWrite steps; the sign is the H-bridge direction), from the torque through the inverse motor model; all 0 while battery_mv is 0.</field>
    </message>
    <message id="30183" name="HIL_TELEMETRY">
      <description>Firmware to rig, every TELEM_DIV control steps: adaptation and estimator state, timing and link health.</description>
      <field type="uint32_t" name="time_us" units="us">time_us of the last sensor frame.</field>
      <field type="float[3]" name="lambda_hat">Parameter estimate [m_p, m_p l, I_p + 2 m_p l^2].</field>
      <field type="float[3]" name="est_pos">Estimated pose x, y, theta.</field>
      <field type="float[3]" name="est_vel">Estimated velocity x', y', theta' (world frame).</field>
      <field type="uint32_t" name="loop_cycles">Last whole loop iteration: parse, step and reply, in board cycles.</field>
      <field type="uint32_t" name="step_cycles_max">Largest step_cycles since the previous telemetry.</field>
      <field type="uint32_t" name="uptime_ms" units="ms">Board time since reset.</field>
      <field type="uint16_t" name="frames_ok">Valid frames received (wraps).</field>
      <field type="uint16_t" name="crc_errors">Frames rejected for a bad CRC.</field>
      <field type="uint16_t" name="rejected">Frames rejected for any other reason (unknown id, bad length, wrong target).</field>
      <field type="uint16_t" name="seq_gaps">Sensor frames missing by sequence number.</field>
      <field type="uint16_t" name="overruns">Steps that ended after the next frame arrived.</field>
      <field type="uint16_t" name="stack_high_water" units="bytes">Most stack ever used (0 where the board cannot tell).</field>
      <field type="uint16_t" name="link_losses">Times the link-loss failsafe tripped.</field>
    </message>
    <message id="30184" name="HIL_FIRMWARE_INFO">
      <description>Firmware to rig: identity, sent in answer to each HEARTBEAT from the rig.</description>
      <field type="uint32_t" name="fw_version">Firmware version, major*10000 + minor*100 + patch.</field>
      <field type="uint32_t" name="dialect_hash">CRC-32 of the dialect XML the firmware was built from.</field>
      <field type="uint32_t" name="build_id">CRC-32 of the firmware's sources and build flags.</field>
      <field type="uint32_t" name="cycle_hz" units="Hz">Rate of the board's cycle counter (16000000 on the AVR).</field>
      <field type="uint16_t" name="sram_static" units="bytes">Static SRAM (.data + .bss); 0 on the host.</field>
      <field type="uint16_t" name="param_count">Number of parameters.</field>
      <field type="char[8]" name="board">Board name: avr, host.</field>
    </message>
    <message id="30185" name="HIL_RESET">
      <description>Rig to firmware: start a run. Sets the estimator pose, resets Lambda_hat to the nominal LAM0_* and clears the step counters. Answered by a HIL_TELEMETRY.</description>
      <field type="float[3]" name="pose">Initial pose x (m), y (m), theta (rad).</field>
      <field type="uint8_t" name="flags">Reserved, 0.</field>
    </message>
    <message id="30186" name="HIL_BOARD_SENSORS">
      <description>Firmware to rig, right after the HIL_ACTUATOR of a step, only from a board that reads its own sensors on its pins (the robot board): what its drivers read and the step ran on, so the float64 reference can be fed the same inputs.</description>
      <field type="uint32_t" name="time_us" units="us">time_us of the sensor frame the step answered.</field>
      <field type="int32_t[4]" name="enc">Cumulative wheel encoder ticks as the quadrature decoders held them, FL, FR, RL, RR.</field>
      <field type="int16_t" name="gyro_z">IMU yaw rate as the I2C driver read it, HIL_SENSOR_FRAME's scale.</field>
      <field type="int16_t" name="heading">IMU heading as the I2C driver read it, HIL_SENSOR_FRAME's binary angle.</field>
      <field type="uint16_t" name="battery_mv" units="mV">Battery voltage as the ADC driver read it.</field>
      <field type="uint8_t" name="flags">Bit 0: range_mm holds a new set of the six rangers, stored for this step; bit 1: a driver reported a fault.</field>
      <extensions/>
      <field type="uint16_t[6]" name="range_mm" units="mm">The rangers' new readings (65535 = no echo) when flags bit 0 is set, else 0 (trimmed off the wire).</field>
    </message>
  </messages>
</mavlink>
