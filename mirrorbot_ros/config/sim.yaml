# Parameters of the sim node (`mirrorbot sim --ros-args --params-file mirrorbot_ros/config/sim.yaml`).
/**/sim:
  ros__parameters:
    rate_hz: 10.0            # read-only; steps per second in timer mode; sim time per step = 1/rate_hz
    lockstep: false          # read-only; true: step as soon as the commanded robots answered (training)
    answer_timeout: 0.25     # read-only; lock-step: re-publish the poses after this many seconds
    max_real_time_factor: 0.0  # read-only; lock-step: at most this many sim s per wall s; 0 = no cap
    wait_for_teacher: auto   # auto | always | never
    wait_for_student: auto   # auto | always | never
    seed: 0                  # read-only; random start poses and resets
    # teacher_start: [1.0, 0.0, 0.0]   # [x m from the front wall, y m lateral, phi deg]; unset = random; setting it moves the robot
    # student_start: [0.5, 0.0, 0.0]
    markers_hz: 10.0         # maximum rate of /arena/markers
    log_every: 10.0          # seconds between progress lines
