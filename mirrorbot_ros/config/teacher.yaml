# Parameters of the teacher and language nodes.
teacher:
  ros__parameters:
    rate_hz: 10.0            # must match the sim: twist magnitudes are one step per 1/rate_hz
    step_cap: 0              # 0 = each behaviour's own STEP_CAP
language:
  ros__parameters:
    words: [go, pick, lift]  # the loop, in order
    p_restart: 0.1           # random restart of the teacher at the start of each cycle
    seed: 0
    reset_timeout: 1.0
    episodes: 0              # 0 = forever
