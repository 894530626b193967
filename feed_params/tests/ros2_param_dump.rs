//! A params file as `ros2 param dump` writes it (block style, nested dicts per dotted name, sorted
//! keys, a fully qualified `/node:` key) reads back to the same names, types and values.

use feed_params::{load_params_file, Value};
use std::path::Path;

#[test]
fn a_ros2_param_dump_file_reads_back_name_for_name() {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/ros2_param_dump_feed_controller.yaml");
    let got = load_params_file(&file, "feed_controller", "/").unwrap();
    let d = |v: &[f64]| Value::DoubleArray(v.to_vec().into());
    let want = vec![
        // `/**:` first (the wildcard section), then the node's own, in file (sorted) order.
        ("use_sim_time", Value::Bool(true)),
        ("command_limit_v", Value::Double(10.0)),
        ("controller", Value::string("mrac")),
        ("cpu_affinity", Value::Integer(-1)),
        ("model.a0", Value::Double(35284.37)),
        ("model.a1", Value::Double(67.3)),
        ("model.gain", Value::Double(7021589.65)),
        ("mrac.leakage", Value::Double(1e-5)),
        ("mrac.rd3.adaptation_gains", d(&[0.2, 20.0, 20.0, 0.2, 0.2, 0.2])),
        ("mrac.rd3.warm_start_from_model", Value::Bool(true)),
        ("mrac.structure", Value::string("relative_degree_3")),
        ("mrac.theta_initial", d(&[])),
        ("pole_placement.feedforward", Value::Bool(false)),
        ("pole_placement.poles_imag", d(&[157.35, -157.35, 0.0])),
        ("pole_placement.poles_real", d(&[-150.0, -150.0, -750.0])),
        ("rate_hz", Value::Double(1000.0)),
        ("reference.waveform", Value::string("")),
        ("thread_priority", Value::Integer(0)),
        ("use_sim_time", Value::Bool(false)),
    ];
    let got: Vec<(&str, Value)> = got.iter().map(|(n, v)| (n.as_str(), v.clone())).collect();
    assert_eq!(got, want);
    // Another node reads only the wildcard section of the same file.
    let other = load_params_file(&file, "feed_plant_sim", "/").unwrap();
    assert_eq!(other, vec![("use_sim_time".to_string(), Value::Bool(true))]);
}
