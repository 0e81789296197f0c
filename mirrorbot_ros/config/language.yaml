# Parameters of the language node, the instructor
# (`mirrorbot language --ros-args --params-file mirrorbot_ros/config/language.yaml`).
/**/language:
  ros__parameters:
    words: [go, pick, lift]  # the loop, in order; a run-time change applies from the next word
    p_restart: 0.1           # random restart of the teacher at the start of each cycle, in [0, 1]
    seed: 0                  # read-only
    reset_timeout: 1.0       # seconds to wait for the sim's reset (/teacher/reset)
    episodes: 0              # stop after this many behaviours; 0 = forever
    rate_hz: 10.0            # read-only; the sim's rate: the re-issue timeout is the step cap at this rate ...
    margin: 2.0              # ... plus this many seconds (alone while the teacher holds)
    start_wait: 3.0          # read-only; seconds to wait for the teacher's status before the first word
