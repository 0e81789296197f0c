# Parameters of the teacher node (`mirrorbot teacher --ros-args --params-file mirrorbot_ros/config/teacher.yaml`).
# The language node has its own file, language.yaml.
/**/teacher:
  ros__parameters:
    rate_hz: 10.0            # read-only; must match the sim: twist magnitudes are one step per 1/rate_hz
    step_cap: 0              # 0 = each behaviour's own STEP_CAP; a run-time change applies at once
    recovery: 0.0            # read-only; recovery demonstrations: injected random actions per step (best trains with 0.1 single / 0.2 hierarchical)
    recovery_run: 1.0        # read-only; mean length of an injected run (hierarchical best: 3.0)
    seed: 0                  # read-only; seed of the injected actions
