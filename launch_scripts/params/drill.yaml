# The drilling cycle (the feed/drill_cycle action), for both nodes; an overlay on the nodes'
# defaults (the paper's design), complete on its own so that a launch file taking one params file
# (robot_cell.launch.py, feed_axis.launch.py params_file:=...) gets all of it:
#   feed_controller --ros-args --params-file paper.yaml --params-file drill.yaml
#   feed_plant_sim  --ros-args --params-file paper.yaml --params-file drill.yaml
#   feed_sim --params-file launch_scripts/params/drill.yaml \
#       --cycle "{surface_position: 0.02, depth: 0.01, feed_rate: 0.002, dwell_time: 0.2, retract_position: 0.0}"
# Figures (checked by feed_sim/tests/drill.rs): blind hole 10 mm at 2 mm/s against 1.5 V, friction
# ×0.5, ×1, ×2, the goal arriving at 150 instants: depth error ≤ 0.03 mm, overshoot ≤ 0.03 mm;
# feed-rate ripple ≤ 0.4 mm/s at ×1.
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
      # the axis hunts around the depth (over 40 goal arrival instants at friction ×2: overshoot
      # up to 0.034 mm, depth error up to 0.038 mm). Held within 30 µm, it stops where it stuck:
      # over 150 instants (stick-slip under the 1 µm quantisation is chaotic: the cycle's times
      # round differently) overshoot and depth error at most 0.03 mm at every friction level.
      hold_deadband_m: 3.0e-5
    # The thrust follows the chip each lip cuts from the bottom the previous lip left (the
    # plant's regenerative chip model): its stiffness (12 V/mm here) is more than the paper's
    # position gain, and with the ESO alone the feed chatters. The controller cuts its own copy
    # of the bottom with the measured positions and cancels the thrust of the chip (learnt while
    # feeding, faded with the chip in the dwell). Set the spindle to the plant's (the cell's).
    drill:
      thrust_compensation: true
      spindle_speed_rpm: 600.0
      cutting_lips: 2
      thrust_feed_exponent: 0.8
      thrust_adaptation_rate: 20.0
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
    # 2 mm/s, feed exponent 0.8, 1.5 mm drill point, 600 rpm, 2 cutting lips: the chip is cut from
    # the bottom the other lip left 50 ms earlier, as the controller's thrust compensation assumes).
    workpiece:
      surface_m: 0.02
      thickness_m: 0.05
