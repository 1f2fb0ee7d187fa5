# Example parameters of the plant node (ros2 run iso_plant plant --ros-args --params-file FILE).
# Zeroed control of the two-story building under 0.1 g El Centro: start table and commander with the
# same file. The plant is the clock master: it starts once its subscribers are matched.
/**:
  ros__parameters:
    building: two_story
    config: zeroed
    excitation: elcentro
    pga_g: 0.1
    duration_s: 5.0
    seed: 0
    dt: 0.0005
    direction: "y"
    table_mode: drive
    bearing: nonlinear
    command: zero                # zero | blwn (open-loop actuator BLWN, SPEC 6.1)
    record: false
    timeout_s: 5.0               # missing input past this: safe state (zero command), run aborted
    startup_timeout_s: 60.0
    realtime: false              # true: pace steps to wall-clock time, count missed deadlines
