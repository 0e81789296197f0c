# The sim for online training: lock-step, as fast as the nodes answer
# (`mirrorbot sim --ros-args --params-file mirrorbot_ros/config/sim_lockstep.yaml`).
/**/sim:
  ros__parameters:
    lockstep: true           # read-only
    answer_timeout: 0.25     # read-only
    max_real_time_factor: 0.0  # read-only; e.g. 20.0 (200 steps/s at 10 Hz) across a slow link
    seed: 0                  # read-only
    markers_hz: 5.0
    log_every: 10.0
