# Example parameters of the commander node (ros2 run iso_controller commander --ros-args --params-file FILE).
# Without controllers the commander plays the prepared command (zero, or the open-loop actuator BLWN);
# with controllers (config active) it applies sat(-K xhat). Zeroed control with a BLWN test command:
/**:
  ros__parameters:
    building: two_story
    config: zeroed
    excitation: none
    duration_s: 5.0
    seed: 0
    dt: 0.0005
    command: blwn
    command_rms_m: 0.0005        # RMS of the actuator BLWN [m]
    command_actuators: ["y"]     # subset of x1, x2, y
    record: false
    timeout_s: 5.0
    startup_timeout_s: 60.0
