# MRAC for the position plant's true relative degree 3 (Gv(s)/s has three poles, no zero): a direct
# normalised-gradient MRAC with regressor filter (s + 300)^2 and reference model M(s)*1000/(s + 1000).
# Starts in MRAC from θ = 0 (cold start); pole placement is not used at all.
# Overlay on the paper's design: node defaults (= paper.yaml) for everything not named here.
#   feed_sim --params-file launch_scripts/params/mrac_rd3.yaml
#   ros2 launch launch_scripts/feed_axis.launch.py params_file:=$PWD/launch_scripts/params/mrac_rd3.yaml
# '/**/node' sections apply in any namespace (a plain 'feed_controller:' key only in the root one).
/**/feed_controller:
  ros__parameters:
    controller: mrac
    mrac:
      structure: relative_degree_3
      adaptation_enabled: true
      # The defaults, spelled out: regressor filter double pole, extra model pole, Γ diagonal,
      # ρ adaptation gain and initial ρ (half the true kp/km ≈ 0.0645).
      rd3:
        filter_pole: 300.0
        model_pole: 1000.0
        adaptation_gains: [0.2, 20.0, 20.0, 0.2, 0.2, 0.2]
        rho_gain: 2.0
        rho_initial: 0.03224
