# Parameters of the student node (`mirrorbot student --ros-args --params-file ...`).
/**/student:
  ros__parameters:
    model: single            # single | hierarchical (a new model; weights override)
    config: paper            # paper | best
    weights: ""              # .npz to load ('' = a new model)
    mode: recognise          # train | recognise | perform | auto (settable at run time)
    save_every: 10000        # learned steps between saves to `out` (0 = only at shutdown)
    out: ""                  # where to save ('' = never)
    total_steps: 0           # training length of a new model (0 = its config's)
    seed: 0
    som_steps: 0             # hierarchical: SOM steps after the HM steps (0 = model default)
    block: 1000              # steps per learned block (= mirrorbot train --block)
    exit_when_trained: false # train mode: save and exit when every step is learned
    publish_activations: true
    activations_hz: 5.0
    rate_hz: 10.0            # must match the sim
    step_cap: 0
    motor_readout: model     # model | argmax | sample (settable at run time: next word)
    network_only: false      # true: no controller memories (settable at run time: next word)
    winner_rule: model       # single layer: model | dot | dot_present | reconstruction (at once)
    buffer: 1000
