# Controller and plant at 2 kHz instead of the paper's 1 kHz. The controller re-discretises the
# observer and the MRAC filters for the new period; the plant's ZOH step follows rate_hz.
# Both rates must agree: the plant steps once per period and the controller computes once per
# measurement. Realtime at 2 kHz needs a quiet machine (check the plant's stats_file for missed cycles).
# Overlay on the paper's design: node defaults (= paper.yaml) for everything not named here.
#   feed_sim --params-file launch_scripts/params/rate_2khz.yaml
/**/feed_controller:
  ros__parameters:
    rate_hz: 2000.0
/**/feed_plant_sim:
  ros__parameters:
    rate_hz: 2000.0
