# The drilling cycle (the feed/drill_cycle action), for both nodes; an overlay on the nodes'
# defaults (the paper's design), complete on its own so that a launch file taking one params file
# (robot_cell.launch.py, feed_axis.launch.py params_file:=...) gets all of it:
#   feed_controller --ros-args --params-file paper.yaml --params-file drill.yaml
#   feed_plant_sim  --ros-args --params-file paper.yaml --params-file drill.yaml
#   feed_sim --params-file launch_scripts/params/drill.yaml \
#       --cycle "{surface_position: 0.02, depth: 0.01, feed_rate: 0.002, dwell_time: 0.2, retract_position: 0.0}"
# Figures (checked by feed_sim/tests/drill.rs): blind hole 10 mm at 2 mm/s against 1.5 V, friction
# ×0.5, ×1, ×2: depth error ≤ 0.02 mm, overshoot ≤ 0.02 mm; feed-rate ripple 0.2 mm/s at ×1.
/**/feed_controller:
  ros__parameters:
    # precision.yaml's pole placement (feed_sim/tests/drill.rs checks these lines equal it): the
    # extended-state observer holds depth against the thrust, and its lumped disturbance estimate
    # is the cycle's thrust estimate (feedback and fault check); the reference feedforward keeps
    # the feed rate; adaptive friction compensation.
    controller: pole_placement
    pole_placement:
      feedforward: true
      integral: false
    observer:
      kind: extended_state
      eso_poles_real: [-1500.0, -1500.0, -1500.0]
      eso_poles_imag: [0.0, 0.0, 0.0]
      # At the bottom of the hole the thrust is gone and the axis must hold still against static
      # friction: with precision.yaml's 3 µm band the disturbance estimate ramps to breakaway and
      # the axis hunts ±15–35 µm around the depth (overshoot 0.04 mm at friction ×1). Held within
      # 30 µm, it stops where it stuck. Over 150 goal arrival instants (stick-slip under the 1 µm
      # quantisation is chaotic: the cycle's times round differently), friction ×1: overshoot at most 0.002 mm,
      # depth error at most 0.028 mm; a 20 µm band still let it slip past the depth (0.066 mm).
      hold_deadband_m: 3.0e-5
    friction_compensation:
      mode: adaptive
      coulomb_v: 0.2
      stribeck_v: 0.1
      stribeck_velocity_m_s: 0.005
      adaptation_rate: 20.0
      max_v: 2.0
/**/feed_plant_sim:
  ros__parameters:
    # A workpiece with its near surface at 20 mm, 50 mm thick (blind holes; a thickness below a
    # hole's depth makes it a through hole), and the plant's default drilling thrust (1.5 V at
    # 2 mm/s, feed exponent 0.8, 1.5 mm drill point, 600 rpm).
    workpiece:
      surface_m: 0.02
      thickness_m: 0.05
