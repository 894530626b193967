# The paper's MRAC scheme as written (Section 3, Eq. 17-22): reference model
# M(s) = 108900/(s^2 + 600 s + 108900), filters bλ/(s + λ) on command and position, L(s) = s + a
# making M·L strictly positive real, gradient adaptation with gain g. It assumes relative degree 2,
# while the position plant has relative degree 3 (see docs / shared notes on the paper's errata);
# keep g < 1, larger gains drift into a saturated limit cycle.
# Overlay on the paper's design: node defaults (= paper.yaml) for everything not named here.
#   feed_sim --params-file launch_scripts/params/mrac_paper.yaml
/**/feed_controller:
  ros__parameters:
    controller: mrac
    mrac:
      structure: paper
      adaptation_enabled: true
      reference_model:
        a1: 600.0
        a0: 108900.0
      paper:
        lambda: 10.0
        b_lambda: 10.0
        a: 300.0
        adaptation_gain: 0.3
