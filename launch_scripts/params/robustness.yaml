# Model mismatch: the simulated plant has 1.3 x the identified gain and 0.7 x the identified
# damping a1, while the controller keeps designing from the nominal model (paper.yaml). Use it to
# compare how pole placement and MRAC cope with a plant that is not the one they were designed for.
# Overlay on the paper's design: node defaults (= paper.yaml) for everything not named here.
#   feed_sim --params-file launch_scripts/params/robustness.yaml --set feed_controller.controller=mrac
/**/feed_plant_sim:
  ros__parameters:
    gain_scale: 1.3
    damping_scale: 0.7
