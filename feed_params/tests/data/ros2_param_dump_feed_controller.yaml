# A params file in the format `ros2 param dump /feed_controller` writes (ros2param's dump verb:
# {node.full_name: {ros__parameters: ...}}, every dotted name split into nested dicts, written by
# PyYAML's yaml.dump(default_flow_style=False): sorted keys, block sequences, `1.0e-05`, `''`),
# produced with the venv's PyYAML from that code path, plus a `/**:` section as launch files write.
/**:
  ros__parameters:
    use_sim_time: true
/feed_controller:
  ros__parameters:
    command_limit_v: 10.0
    controller: mrac
    cpu_affinity: -1
    model:
      a0: 35284.37
      a1: 67.3
      gain: 7021589.65
    mrac:
      leakage: 1.0e-05
      rd3:
        adaptation_gains:
        - 0.2
        - 20.0
        - 20.0
        - 0.2
        - 0.2
        - 0.2
        warm_start_from_model: true
      structure: relative_degree_3
      theta_initial: []
    pole_placement:
      feedforward: false
      poles_imag:
      - 157.35
      - -157.35
      - 0.0
      poles_real:
      - -150.0
      - -150.0
      - -750.0
    rate_hz: 1000.0
    reference:
      waveform: ''
    thread_priority: 0
    use_sim_time: false
