# Example parameters of the player (ros2 run iso_lab player --ros-args --params-file FILE).
# Lock-step source: replay the recorded ground motion into a live plant (the player stands in for
# the table and answers /plant/base_reaction[k] with step k+1 of the recorded topics).
player:
  ros__parameters:
    bag: runs/elc_passive        # run directory (or its bag/)
    topics: ["/table/acceleration"]   # every topic must reach min_subscribers before playing
    trigger: /plant/base_reaction   # '' = paced by the recorded stamps
    lead: 1
    rate: 1.0                    # paced mode: speed factor, 0.0 = as fast as possible
    min_subscribers: -1          # -1: 1 in lock-step mode, 0 when paced
