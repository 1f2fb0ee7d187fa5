# Example parameters of the shake-table node (ros2 run iso_table table --ros-args --params-file FILE).
# The experiment fields are shared by every loop node (use the same file for table, plant, commander
# and estimator; '/**' matches any node name). Instead of the fields, pass one ExperimentSpec JSON:
#   -p experiment:=run_dir/experiment.json   (what isolab's harness does)
/**:
  ros__parameters:
    building: two_story          # two_story | six_story
    config: passive              # passive | zeroed | active
    excitation: elcentro         # blwn | none | elcentro | kobe | synthetic | <record key> | <file.AT2>
    pga_g: 0.1                   # target PGA [g]; 0.0 = the excitation's default
    duration_s: 5.0              # [s]; 0.0 = whole record
    seed: 0
    dt: 0.0005                   # loop period [s] (2 kHz)
    direction: "y"               # y | xy
    table_mode: drive            # drive | bypass
    bearing: nonlinear           # nonlinear | linear
    record: false                # true: also wait for the recorder before the first loop message
    timeout_s: 5.0               # wall-clock timeout on loop inputs [s]
    startup_timeout_s: 60.0      # graph connection and first inputs [s]
