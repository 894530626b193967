# The paper's design ("Dynamic control for the feed system of a robotic drilling end-effector"),
# in ROS 2 params-file format. Used by feed_sim by default and by launch_scripts/demo.sh.
# Numbers are design inputs (poles, reference model), never results: gains are computed from them at
# start-up. The plant model (Eq. 4, Gv(s) = 7021589.65 / (s^2 + 67.3 s + 35284.37) mm/s per V, and the
# +-10 V drive) is both nodes' default, written once in feed_model; override model.gain_m_per_v_s3
# [m/(V s^3), SI], model.a1, model.a0, command_limit_v in either section to change it.
feed_controller:
  ros__parameters:
    controller: pole_placement
    rate_hz: 1000.0
    # Section 2.1: dominant pair -150 ± 157.35j (overshoot <= 5 %), third pole -750.
    pole_placement:
      poles_real: [-150.0, -150.0, -750.0]
      poles_imag: [157.35, -157.35, 0.0]
    # Section 2.2: reduced-order observer (lambda + 200)^2. The paper prints lambda^2 + 400 lambda + 4000,
    # a misprint: its own gains e1 = -17675.08, e2 = 332.7 realise (lambda + 200)^2.
    observer:
      poles_real: [-200.0, -200.0]
      poles_imag: [0.0, 0.0]
    # Section 3: reference model M(s) = 108900 / (s^2 + 600 s + 108900) (Eq. 17).
    mrac:
      reference_model:
        a1: 600.0
        a0: 108900.0
feed_plant_sim:
  ros__parameters:
    rate_hz: 1000.0
    # Eq. 3 friction, input-referred (the paper gives no numbers; a plausible set).
    friction:
      coulomb: 0.2
      stribeck: 0.1
    quantization: 1.0e-6
