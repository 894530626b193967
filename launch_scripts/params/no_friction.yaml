# The identified linear plant alone: no Coulomb, Stribeck or extra viscous friction (Eq. 3 off).
# With it pole placement shows the pure lag of the design on the 2 Hz sine; compare with
# paper.yaml (friction 0.2 V + 0.1 V) to see what friction adds.
# Overlay on the paper's design: node defaults (= paper.yaml) for everything not named here.
#   feed_sim --params-file launch_scripts/params/no_friction.yaml
/**/feed_plant_sim:
  ros__parameters:
    friction:
      coulomb: 0.0
      stribeck: 0.0
      viscous_v_per_m_s: 0.0
