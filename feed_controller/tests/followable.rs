//! References the loop cannot follow are refused (issue 13): a sine needs at least 20 samples per
//! period at rate_hz, on the topic and as reference.* parameters. Before, a 10 kHz or a 600 Hz
//! sine was accepted (aliasing, bang-bang saturation); a small one passes the motion limits, so
//! only the rate can refuse it.

use feed_controller::params::{ControllerConfig, PARAMS};
use feed_controller::reference::{ReferenceError, ReferenceProfile, Waveform};
use feed_controller::supervisor::Supervisor;
use feed_params::{ParamSet, Value};

/// A 60 Hz sine of 10 µm: 3.8 mm/s, 1.4 m/s², 536 m/s³, inside the default motion limits.
const FAST_SMALL_SINE: ReferenceProfile = ReferenceProfile { frequency_hz: 60.0, amplitude_m: 1e-5, ..ReferenceProfile::PAPER_SINE };

fn config(sets: &[(&str, Value)]) -> Result<ControllerConfig, feed_controller::ConfigError> {
    let mut p = ParamSet::defaults(&PARAMS);
    for (k, v) in sets {
        p.set(k, v).unwrap();
    }
    ControllerConfig::from_params(&p)
}

#[test]
fn a_sine_faster_than_a_twentieth_of_the_rate_is_refused_on_the_topic() {
    assert_eq!(FAST_SMALL_SINE.waveform, Waveform::Sine);
    let mut sup = Supervisor::new(&config(&[]).unwrap()).unwrap();
    match sup.set_profile(&FAST_SMALL_SINE) {
        Err(ReferenceError::TooFastForRate { max_hz, .. }) => assert_eq!(max_hz, 50.0),
        other => panic!("{other:?}"),
    }
    // At 2 kHz the same sine has 33 samples per period.
    let mut fast = Supervisor::new(&config(&[("rate_hz", Value::Double(2000.0))]).unwrap()).unwrap();
    assert_eq!(fast.set_profile(&FAST_SMALL_SINE), Ok(()));
    assert_eq!(sup.set_profile(&ReferenceProfile::PAPER_SINE), Ok(()));
}

#[test]
fn and_as_parameters() {
    let sine = |hz: f64| {
        vec![
            ("reference.waveform", Value::string("sine")),
            ("reference.amplitude", Value::Double(1e-5)),
            ("reference.frequency", Value::Double(hz)),
        ]
    };
    let err = config(&sine(60.0)).unwrap_err().to_string();
    assert!(err.starts_with("reference.frequency:") && err.contains("rate_hz = 1000"), "{err}");
    assert!(config(&sine(50.0)).is_ok());
    let mut sets = sine(60.0);
    sets.push(("rate_hz", Value::Double(2000.0)));
    assert!(config(&sets).is_ok());
}
