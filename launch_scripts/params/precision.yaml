# The most accurate configuration found for the feed axis (issue 11; why each piece is needed is in
# the team's notes/beyond-the-paper.md). An overlay on the paper's design (paper.yaml stays the
# paper's): everything not named here keeps the node defaults.
#   feed_sim --params-file launch_scripts/params/precision.yaml
#   feed_sim --params-file launch_scripts/params/precision.yaml --set feed_controller.controller=mrac
# Both laws are configured: pole placement runs by default, a live switch to `controller: mrac`
# finds the least-squares MRAC below.
#
# Figures (feed_sim, r = 50 sin 4πt mm, 1 kHz, peaks over the last 2 s of 20 s, worst over four
# sine phases ¼ sample apart; friction ×k = paper.yaml's Coulomb 0.2 V + Stribeck 0.1 V times k,
# the compensation keeping its own nominal settings), checked by feed_sim/tests/precision.rs:
#   pole placement r − y:  no friction 0.002 mm, ×0.5 0.002, ×1 0.005, ×2 0.009 mm
#   MRAC (least squares) y − ym:  no friction 0.005 mm, ×0.5…×2 ≤ 0.041 mm (the README's table)
# Over a network, set delay_compensation_s to the delay from the sample to the drive applying
# its answer: 0.6 ms uncompensated and this loop saturates; a period or more it does not survive.
/**/feed_controller:
  ros__parameters:
    controller: pole_placement
    # --- Pole placement ------------------------------------------------------------------------
    # The paper's K (poles −150 ± 157.35j, −750) stays; what changes is what it acts on.
    pole_placement:
      # K·[r, ṙ, r̈] + (r⃛ + a1·r̈ + a0·ṙ)/gain, the plant inverse at t + Ts/2: the paper's 4.83 mm
      # lag on the sine (velocity-error constant 130 1/s) becomes 0.002 mm without friction.
      feedforward: true
      # Not needed with the extended-state observer (it already removes steady error); on, it
      # only slows the response to a reversal.
      integral: false
    observer:
      # The reduced-order observer turns any unmodelled input into ≈ 3 mm/V of error (its
      # velocity and acceleration estimates are biased). The ESO estimates v, a and a lumped input
      # disturbance d (friction left over, thrust, gain error) and the law adds d̂: ≤ 0.0005 mm/V.
      kind: extended_state
      eso_poles_real: [-1500.0, -1500.0, -1500.0]
      eso_poles_imag: [0.0, 0.0, 0.0]
      # Holding still within 3 µm of the setpoint, d̂ is held: otherwise an axis held by static
      # friction sees d̂ ramp to breakaway and hunts ±15 µm around a step (stick-slip).
      hold_deadband_m: 3.0e-6
    # Coulomb amplitude learnt from the ESO's residual d̂·sgn(v_ref); the sign for the coming
    # period is the reference velocity's one sample ahead (ties at v = 0 by the acceleration), so
    # a reversal on the sampling grid does not stick. The ESO alone leaves 0.035–0.078 mm at
    # friction ×0.5…×2; learnt, 0.027–0.032 mm; with the reversal kick, 0.002–0.009 mm.
    friction_compensation:
      mode: adaptive
      coulomb_v: 0.2
      stribeck_v: 0.1
      stribeck_velocity_m_s: 0.005
      adaptation_rate: 20.0
      max_v: 2.0
      # At each velocity reversal a jerk pulse of 10 × the learnt breakaway (3 V at friction ×1)
      # carries the axis through v = 0, and that period's compensation is the friction it meets
      # on average. Without it the ±0.3–0.5 V the ESO chatters on the 1 µm encoder decides at
      # random whether a reversal sticks (a third did; 20–30 µm each): RMS 2.0–3.3 µm, peaks
      # 27–35 µm; with it no reversal sticks: RMS 0.7–1.2 µm, peaks 2.5–10 µm.
      reversal_kick: 10.0
    # --- MRAC ----------------------------------------------------------------------------------
    # Relative-degree-3 structure with recursive least squares on the direct input-error model
    # Wm·u = θᵀ[y, Wm·ω1, Wm·y, Wm·ω2] (the paper's future work): e0 < 0.01 mm within 0.15 s
    # from θ = 0 or from the warm start, on plants with gain ×0.7…×1.3 and damping ×2. With
    # friction it needs the Coulomb regressors (hard sign of the reference-model velocity); the
    # law then compensates friction itself and friction_compensation above stays out of its way.
    # The divergence guard restarts it from θ* of the nominal model if |y − ym| exceeds 20 mm.
    mrac:
      structure: relative_degree_3
      adaptation_law: least_squares
      friction_regressor: true
      ls:
        forgetting_per_ms: 0.995
        trace_max: 6.0
        dead_zone_v: 0.02
        c0_min: 2.0
        c0_max: 100.0
      guard:
        model_error_max_m: 0.02
        fallback: warm_start
      rd3:
        warm_start_from_model: true
