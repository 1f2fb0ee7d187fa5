# Example parameters of the estimator node (ros2 run iso_estimator estimator --ros-args --params-file FILE).
# Active control needs a controller artifact (isolab design --building two_story --controller F1);
# the same file then serves table, plant, commander and estimator.
/**:
  ros__parameters:
    building: two_story
    config: active
    excitation: elcentro
    pga_g: 0.1
    duration_s: 5.0
    seed: 0
    dt: 0.0005
    direction: "y"
    table_mode: drive
    controllers: ["controllers/two_story/F1.json"]
    controller_mode: active      # active | open_loop (loop-gain test, needs command: blwn)
    pre_run_s: 0.5               # quiet window in which the DC offsets are measured [s]
    record: false
    timeout_s: 5.0
    startup_timeout_s: 60.0
