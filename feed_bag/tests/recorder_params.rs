//! The feed_recorder's parameter table and configuration: defaults, the `topics` syntax, and
//! refusals with reasons (in the library and from the binary, exit code 2, before any DDS).
use feed_bag::node::{parse_topics, RecorderConfig, RecorderError, DEFAULT_TOPICS, KNOWN_TYPES, PARAMS};
use feed_params::{ParamSet, Value};
use std::process::Command;
use std::time::Duration;

fn config(changes: &[(&str, Value)]) -> Result<RecorderConfig, RecorderError> {
    let mut p = ParamSet::defaults(&PARAMS);
    for (n, v) in changes {
        p.set(n, v).unwrap();
    }
    RecorderConfig::from_params(&p)
}

fn reason(r: Result<RecorderConfig, RecorderError>) -> String {
    match r {
        Err(e) => {
            assert_eq!(e.exit_code(), 2, "{e}");
            e.to_string()
        }
        Ok(c) => panic!("accepted: {c:?}"),
    }
}

#[test]
fn defaults_record_the_feed_topics_clock_parameter_events_and_rosout() {
    let c = config(&[]).unwrap();
    let names: Vec<&str> = c.topics.iter().map(|t| t.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "feed/joint_states",
            "feed/command",
            "feed/controller_state",
            "feed/reference_profile",
            "feed/setpoint",
            "/clock",
            "/parameter_events",
            "/rosout"
        ]
    );
    assert_eq!(c.output, None);
    assert_eq!(c.options.chunk_max_duration, Duration::from_secs(1));
    assert_eq!(c.options.split_max_bytes, None);
    assert_eq!(c.options.split_max_duration, None);
    assert_eq!(c.topics.len(), DEFAULT_TOPICS.len());
    assert!(c.topics.iter().zip(&DEFAULT_TOPICS).all(|(c, d)| c.name == d.name && c.type_name == d.type_name));
}

#[test]
fn table_rows_are_documented_and_read_only() {
    for name in ["topics", "output", "chunk_max_duration_s", "split_max_bytes", "split_max_duration_s"] {
        let spec = PARAMS.spec(name).unwrap_or_else(|| panic!("{name} missing"));
        assert!(spec.description.len() > 30, "{name}");
        assert!(!spec.runtime, "{name} is read at start-up only");
    }
    assert_eq!(PARAMS.spec("chunk_max_duration_s").unwrap().default, Value::Double(1.0));
    assert!(PARAMS.markdown().contains("split_max_bytes"));
}

#[test]
fn split_and_chunk_parameters_reach_the_bag_options() {
    let c = config(&[
        ("chunk_max_duration_s", Value::Double(0.5)),
        ("split_max_bytes", Value::Integer(10_000_000)),
        ("split_max_duration_s", Value::Double(60.0)),
        ("output", Value::string("runs/a")),
    ])
    .unwrap();
    assert_eq!(c.options.chunk_max_duration, Duration::from_millis(500));
    assert_eq!(c.options.split_max_bytes, Some(10_000_000));
    assert_eq!(c.options.split_max_duration, Some(Duration::from_secs(60)));
    assert_eq!(c.output.as_deref(), Some(std::path::Path::new("runs/a")));
}

#[test]
fn topics_take_known_names_in_any_namespace_and_explicit_types() {
    let t = parse_topics(" feed/command , /arm1/feed/joint_states,extra/volts:std_msgs/msg/Float64,clock").unwrap();
    let got: Vec<(&str, &str)> = t.iter().map(|s| (s.name.as_str(), s.type_name)).collect();
    assert_eq!(
        got,
        [
            ("feed/command", "feed_msgs/msg/DriveCommand"),
            ("/arm1/feed/joint_states", "sensor_msgs/msg/JointState"),
            ("extra/volts", "std_msgs/msg/Float64"),
            ("clock", "rosgraph_msgs/msg/Clock"),
        ]
    );
}

#[test]
fn bad_topics_are_refused_with_what_to_do() {
    let r = reason(config(&[("topics", Value::string("feed/joint_states,my/odd_topic"))]));
    assert!(r.contains("my/odd_topic") && r.contains("pkg/msg/Type") && r.contains(KNOWN_TYPES[0]), "{r}");
    let r = reason(config(&[("topics", Value::string("x:std_msgs/msg/String"))]));
    assert!(r.contains("std_msgs/msg/String") && r.contains("not one the recorder knows"), "{r}");
    let r = reason(config(&[("topics", Value::string("feed/command,,feed/setpoint"))]));
    assert!(r.contains("empty entry"), "{r}");
    let r = reason(config(&[("topics", Value::string("feed/command,feed/command"))]));
    assert!(r.contains("twice"), "{r}");
    let r = reason(config(&[("topics", Value::string("feed/set point:std_msgs/msg/Float64"))]));
    assert!(r.contains("' ' is not allowed"), "{r}");
    let r = reason(config(&[("topics", Value::string("a//feed/command"))]));
    assert!(r.contains("empty segments"), "{r}");
}

#[test]
fn out_of_range_values_are_refused_by_the_table() {
    let mut p = ParamSet::defaults(&PARAMS);
    assert!(p.set("chunk_max_duration_s", &Value::Double(0.0)).is_err());
    // 4 ns passed the old check (> 0) and made the receive timer's interval 0: a panic.
    for tiny in [4e-9, 1e-6, 0.000_999] {
        assert!(p.set("chunk_max_duration_s", &Value::Double(tiny)).is_err(), "{tiny}");
    }
    assert!(p.set("chunk_max_duration_s", &Value::Double(0.001)).is_ok());
    assert!(p.set("split_max_bytes", &Value::Integer(-1)).is_err());
    assert!(p.set("split_max_duration_s", &Value::Double(-1.0)).is_err());
}

#[test]
fn the_binary_refuses_bad_parameters_before_joining_dds() {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("recorder-params-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (arg, expect) in [
        ("topics:=nowhere/special", "its type is not known"),
        ("chunk_max_duration_s:=0.0", "chunk_max_duration_s"),
        ("chunk_max_duration_s:=0.000000004", "chunk_max_duration_s"),
        ("no_such_param:=1", "no_such_param"),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_feed_recorder"))
            .args(["--ros-args", "-p", arg])
            .current_dir(&dir)
            .env("ROS_DOMAIN_ID", "84")
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{arg}: {stderr}");
        assert!(stderr.contains(expect), "{arg}: {stderr}");
    }
    assert!(!dir.join("bags").exists(), "no bag is created for a refused configuration");
}

#[test]
fn an_existing_output_directory_is_not_overwritten() {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("recorder-exists-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("keep.txt"), "data").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_feed_recorder"))
        .args(["--ros-args", "-p", &format!("output:={}", dir.display()), "-p", "topics:=feed/command"])
        .env("ROS_DOMAIN_ID", "85")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("already exists"), "{stderr}");
    assert_eq!(std::fs::read_to_string(dir.join("keep.txt")).unwrap(), "data");
}
