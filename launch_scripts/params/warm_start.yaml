# MRAC (relative_degree_3) warm start: starts in MRAC from the θ and ρ it had converged to,
# instead of θ = 0 and ρ = half the true value, so the start-up transient of the adaptation is gone.
# How it was produced (generated file: edit the script, not this file):
#   launch_scripts/make_warm_start.sh 60
# which ran
#   feed_sim --set feed_controller.controller=mrac --set feed_controller.mrac.structure=relative_degree_3 \
#            --duration 60 --bag DIR
# (paper.yaml, friction on, the paper's 2 Hz / 50 mm sine) and read θ and ρ of the last
# feed/controller_state in the bag (t = 59.999 s). That run's last 2 s:
#   tracking error r-y (window)     4.1552 mm    2.9787 mm      not settled
#   model error y-ym (window)       0.1961 mm    0.1214 mm      not settled
#   model error last >= 0.1 mm         59.961 s
# The values belong to this plant, this reference model and this structure: with another
# structure the length of θ differs and the node refuses the file.
/**/feed_controller:
  ros__parameters:
    controller: mrac
    mrac:
      structure: relative_degree_3
      theta_initial: [15.51859882755699, -5.106617355249567, -15.824432004438895, -70.73176426684299, 106.62850128701812, 55.21330092338279]
      rd3:
        rho_initial: 0.06450840792151614
