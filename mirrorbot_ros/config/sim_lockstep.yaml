# The sim for online training: lock-step, as fast as the nodes answer.
sim:
  ros__parameters:
    lockstep: true
    answer_timeout: 0.25
    seed: 0
    markers_hz: 5.0
    log_every: 10.0
