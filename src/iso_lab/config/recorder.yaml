# Example parameters of the recorder (ros2 run iso_lab recorder --ros-args --params-file FILE).
recorder:
  ros__parameters:
    output: runs/by_hand         # run directory to create (bag/ + run.json)
    overwrite: false
    compression: zstd            # zstd | lz4 | none (MCAP chunk compression)
    experiment: ""               # ExperimentSpec JSON: full run.json like the in-process engine
    quiet_s: 3.0                 # after the run ended: silence that counts as complete [s]
    batch_s: 0.002               # pause after each drain (messages taken in batches) [s]
