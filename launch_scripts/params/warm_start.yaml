# MRAC (relative_degree_3) warm start from adapted parameters: θ and ρ as the adaptation left
# them after 300 s on the simulated plant with friction, instead of the controller's default
# start (θ*, ρ* matching the nominal frictionless model: mrac.rd3.warm_start_from_model) or the
# paper's θ(0) = 0 (mrac.rd3.warm_start_from_model: false; that one has not converged after 60 s).
# Generated file: edit launch_scripts/make_warm_start.sh, not this file. Reproduce with
#   launch_scripts/make_warm_start.sh 300
# which ran
#   feed_sim --set feed_controller.controller=mrac --set feed_controller.mrac.structure=relative_degree_3 \
#            --duration 300 --bag DIR
# (paper.yaml, friction on, the paper's 2 Hz / 50 mm sine) and read θ and ρ of the last
# feed/controller_state in the bag. θ and ρ over that run:
#   t =   0.000 s: θ = [15.509, -5.109, -16.556, -70.732, 106.62, 55.222], ρ = 0.064477
#   t = 150.000 s: θ = [15.522, -5.1058, -15.558, -70.732, 106.63, 55.21], ρ = 0.064507
#   t = 299.999 s: θ = [15.522, -5.1055, -15.508, -70.732, 106.63, 55.209], ρ = 0.064506
# θ3 still creeps slowly: "converged" means the model error hardly shrinks any more.
# That run's last 2 s (feed_sim table):
#   tracking error r-y (window)     4.0825 mm    2.9275 mm      not settled
#   model error y-ym (window)       0.1881 mm    0.0903 mm      not settled
#   model error last >= 0.1 mm        299.933 s
# Effect, 20 s of feed_sim MRAC from t = 0: model error RMS 0.1951 mm from the default start,
# 0.0903 mm from this file.
# The values belong to this plant, this reference model and this structure: with another
# structure the length of θ differs and the node refuses the file.
/**/feed_controller:
  ros__parameters:
    controller: mrac
    mrac:
      structure: relative_degree_3
      theta_initial: [15.521872613962998, -5.1054605283519185, -15.508345313070679, -70.73239007543702, 106.6304329299624, 55.208803823903864]
      rd3:
        rho_initial: 0.06450598302627404
