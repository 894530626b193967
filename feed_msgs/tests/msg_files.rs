//! The Rust structs agree with the .msg files (field names and types, in order, recursively),
//! serialise and decode, refuse malformed bytes; hashes equal the rosidl-generated ones.
//!
//! The Rust side's shape is read from the serde derive itself (a probing Deserializer), so the
//! check cannot drift from the structs.

use std::path::Path;

use feed_msgs::spec::{ArrayKind, BaseType, MsgSpec, Primitive};
use feed_msgs::{action::*, builtin_interfaces::*, msg::*, rcl_interfaces::*, rosgraph_msgs::*, sensor_msgs::*, std_msgs::*};
use feed_msgs::{definition_of, from_cdr, from_cdr_exact, to_cdr, to_cdr_into, CdrError, RosMessage, KNOWN_TYPES};
use serde::de::{self, DeserializeSeed, Deserializer, SeqAccess, Visitor};

#[derive(Debug, Clone, PartialEq)]
enum Shape {
    Unknown,
    Prim(&'static str),
    Seq(Box<Shape>),
    Struct(Vec<(String, Shape)>),
}

struct Probe<'a>(&'a mut Shape);

macro_rules! prim {
    ($($m:ident $visit:ident $name:literal $val:expr;)*) => {$(
        fn $m<V: Visitor<'de>>(self, v: V) -> Result<V::Value, Self::Error> {
            *self.0 = Shape::Prim($name);
            v.$visit($val)
        }
    )*};
}

impl<'de> Deserializer<'de> for Probe<'_> {
    type Error = de::value::Error;
    prim! {
        deserialize_bool visit_bool "bool" false;
        deserialize_i8 visit_i8 "int8" 0; deserialize_u8 visit_u8 "uint8" 0;
        deserialize_i16 visit_i16 "int16" 0; deserialize_u16 visit_u16 "uint16" 0;
        deserialize_i32 visit_i32 "int32" 0; deserialize_u32 visit_u32 "uint32" 0;
        deserialize_i64 visit_i64 "int64" 0; deserialize_u64 visit_u64 "uint64" 0;
        deserialize_f32 visit_f32 "float32" 0.0; deserialize_f64 visit_f64 "float64" 0.0;
        deserialize_string visit_string "string" String::new();
        deserialize_str visit_string "string" String::new();
    }
    fn deserialize_seq<V: Visitor<'de>>(self, v: V) -> Result<V::Value, Self::Error> {
        let mut elem = Shape::Unknown;
        let r = v.visit_seq(Elems { shapes: std::slice::from_mut(&mut elem), i: 0 })?;
        *self.0 = Shape::Seq(Box::new(elem));
        Ok(r)
    }
    fn deserialize_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        fields: &'static [&'static str],
        v: V,
    ) -> Result<V::Value, Self::Error> {
        let mut shapes = vec![Shape::Unknown; fields.len()];
        let r = v.visit_seq(Elems { shapes: &mut shapes, i: 0 })?;
        *self.0 = Shape::Struct(fields.iter().map(|f| f.to_string()).zip(shapes).collect());
        Ok(r)
    }
    fn deserialize_any<V: Visitor<'de>>(self, _v: V) -> Result<V::Value, Self::Error> {
        Err(de::Error::custom("a CDR message type must not need deserialize_any"))
    }
    serde::forward_to_deserialize_any! {
        i128 u128 char bytes byte_buf option unit unit_struct newtype_struct tuple tuple_struct
        map enum identifier ignored_any
    }
}

struct Elems<'a> {
    shapes: &'a mut [Shape],
    i: usize,
}

impl<'de> SeqAccess<'de> for Elems<'_> {
    type Error = de::value::Error;
    fn next_element_seed<T: DeserializeSeed<'de>>(&mut self, seed: T) -> Result<Option<T::Value>, Self::Error> {
        let Some(slot) = self.shapes.get_mut(self.i) else { return Ok(None) };
        self.i += 1;
        seed.deserialize(Probe(slot)).map(Some)
    }
}

fn rust_shape<T: RosMessage>() -> Shape {
    let mut s = Shape::Unknown;
    T::deserialize(Probe(&mut s)).expect("probe");
    s
}

fn prim_rust_name(p: Primitive) -> &'static str {
    match p {
        Primitive::Bool => "bool",
        Primitive::Byte | Primitive::Char | Primitive::UInt8 => "uint8",
        Primitive::Int8 => "int8",
        Primitive::Int16 => "int16",
        Primitive::UInt16 => "uint16",
        Primitive::Int32 => "int32",
        Primitive::UInt32 => "uint32",
        Primitive::Int64 => "int64",
        Primitive::UInt64 => "uint64",
        Primitive::Float32 => "float32",
        Primitive::Float64 => "float64",
        Primitive::String { .. } | Primitive::WString { .. } => "string",
    }
}

/// The shape the .msg file prescribes, resolving nested types through the crate's definitions.
fn msg_shape(type_name: &str) -> Shape {
    let text = definition_of(type_name).unwrap_or_else(|| panic!("no definition of {type_name}"));
    let spec = MsgSpec::parse(type_name, text).unwrap();
    Shape::Struct(
        spec.fields
            .iter()
            .map(|f| {
                let base = match &f.ty.base {
                    BaseType::Primitive(p) => Shape::Prim(prim_rust_name(*p)),
                    BaseType::Nested { package, name } => msg_shape(&format!("{package}/{name}")),
                };
                let shape = match f.ty.array {
                    ArrayKind::Single => base,
                    ArrayKind::Unbounded | ArrayKind::Bounded(_) => Shape::Seq(Box::new(base)),
                    ArrayKind::Fixed(_) => panic!("no fixed arrays in these types"),
                };
                (f.name.clone(), shape)
            })
            .collect(),
    )
}

fn check_fields<T: RosMessage>() {
    assert_eq!(rust_shape::<T>(), msg_shape(T::TYPE_NAME), "{} differs from its .msg", T::TYPE_NAME);
}

#[test]
fn rust_structs_match_msg_files() {
    check_fields::<Time>();
    check_fields::<Header>();
    check_fields::<Float64>();
    check_fields::<JointState>();
    check_fields::<Clock>();
    check_fields::<Log>();
    check_fields::<ParameterEvent>();
    check_fields::<Parameter>();
    check_fields::<ParameterValue>();
    check_fields::<ReferenceProfile>();
    check_fields::<DriveCommand>();
    check_fields::<ControllerState>();
    check_fields::<DrillCycleGoal>();
    check_fields::<DrillCycleResult>();
    check_fields::<DrillCycleFeedback>();
}

/// The goal, result and feedback are the three sections of the .action file, each without the
/// `---` lines, so together (with the separators) they are the whole file.
#[test]
fn drill_cycle_sections_are_the_action_file() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("action/DrillCycle.action");
    let file = std::fs::read_to_string(path).unwrap();
    let joined = [DrillCycleGoal::DEFINITION, DrillCycleResult::DEFINITION, DrillCycleFeedback::DEFINITION].join("---\n");
    assert_eq!(joined, file);
    let fields = |def: &str, ty: &str| -> Vec<String> {
        MsgSpec::parse(ty, def).unwrap().fields.into_iter().map(|f| f.name).collect()
    };
    assert_eq!(
        fields(DrillCycleGoal::DEFINITION, DrillCycleGoal::TYPE_NAME),
        ["surface_position", "depth", "feed_rate", "approach_clearance", "rapid_velocity", "dwell_time", "retract_position", "peck_depth"]
    );
    assert_eq!(
        fields(DrillCycleResult::DEFINITION, DrillCycleResult::TYPE_NAME),
        ["success", "message", "depth_reached", "depth_error", "max_overshoot", "feed_rate_ripple", "cycle_time"]
    );
    assert_eq!(
        fields(DrillCycleFeedback::DEFINITION, DrillCycleFeedback::TYPE_NAME),
        ["phase", "position", "depth_remaining", "tracking_error", "feed_rate", "thrust_estimate"]
    );
}

#[test]
fn drill_cycle_round_trips() {
    let goal = DrillCycleGoal {
        surface_position: 0.02,
        depth: 0.01,
        feed_rate: 0.002,
        approach_clearance: 0.001,
        rapid_velocity: 0.05,
        dwell_time: 0.2,
        retract_position: 0.0,
        peck_depth: 0.0025,
    };
    let bytes = to_cdr(&goal);
    assert_eq!(bytes.len(), 4 + 8 * 8);
    assert_eq!(from_cdr_exact::<DrillCycleGoal>(&bytes).unwrap(), goal);
    let result = DrillCycleResult { success: true, message: "ok".into(), depth_reached: 0.01, ..Default::default() };
    // bool, then the string's u32 length at offset 4, "ok\0", padding to 8, five float64
    let bytes = to_cdr(&result);
    assert_eq!(bytes.len(), 4 + 4 + 4 + 3 + 5 + 5 * 8);
    assert_eq!(from_cdr_exact::<DrillCycleResult>(&bytes).unwrap(), result);
    let fb = DrillCycleFeedback { phase: "feed".into(), position: 0.0251, thrust_estimate: 1.5, ..Default::default() };
    assert_eq!(from_cdr_exact::<DrillCycleFeedback>(&to_cdr(&fb)).unwrap(), fb);
}

#[test]
fn feed_msgs_definitions_are_the_msg_files() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("msg");
    for (ty, def) in [
        ("ReferenceProfile", ReferenceProfile::DEFINITION),
        ("DriveCommand", DriveCommand::DEFINITION),
        ("ControllerState", ControllerState::DEFINITION),
    ] {
        assert_eq!(std::fs::read_to_string(dir.join(format!("{ty}.msg"))).unwrap(), def);
    }
    let state = MsgSpec::parse(ControllerState::TYPE_NAME, ControllerState::DEFINITION).unwrap();
    assert_eq!(state.fields.len(), 34);
    assert_eq!(state.fields.last().unwrap().name, "last_stall_duration");
}

#[test]
fn every_type_has_a_definition_and_a_parseable_schema() {
    for t in KNOWN_TYPES {
        let text = definition_of(t).unwrap();
        MsgSpec::parse(t, text).unwrap();
    }
    assert!(definition_of("feed_msgs/Nope").is_none());
    assert!(definition_of("not a type").is_none());
}

/// rosidl's own hashes, from the .json files copied from the wheels next to the .msg files.
#[test]
fn type_hashes_match_rosidl_json() {
    fn check<T: RosMessage>() {
        let t = feed_msgs::split_type_name(T::TYPE_NAME).unwrap();
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join(format!("ros/{}/msg/{}.json", t.package, t.name));
        let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let expected = json["type_hashes"]
            .as_array()
            .unwrap()
            .iter()
            .find(|h| h["type_name"] == T::TYPE_NAME)
            .unwrap()["hash_string"]
            .as_str()
            .unwrap()
            .to_string();
        assert_eq!(T::type_hash(), expected, "{}", T::TYPE_NAME);
    }
    check::<Time>();
    check::<Header>();
    check::<Float64>();
    check::<JointState>();
    check::<Clock>();
    check::<Log>();
    check::<ParameterEvent>();
    check::<Parameter>();
    check::<ParameterValue>();
}

#[test]
fn schema_lists_each_dependency_once_in_rosbag2_order() {
    let s = ParameterEvent::schema_text();
    let deps: Vec<&str> = s.lines().filter_map(|l| l.strip_prefix("MSG: ")).collect();
    assert_eq!(deps, ["builtin_interfaces/Time", "rcl_interfaces/Parameter", "rcl_interfaces/ParameterValue"]);
    assert!(s.starts_with(ParameterEvent::DEFINITION));
    let sep = format!("\n{}\nMSG: ", "=".repeat(80));
    assert_eq!(s.matches(&sep).count(), 3);
    let j = JointState::schema_text();
    let deps: Vec<&str> = j.lines().filter_map(|l| l.strip_prefix("MSG: ")).collect();
    assert_eq!(deps, ["std_msgs/Header", "builtin_interfaces/Time"]);
    assert_eq!(Float64::schema_text(), Float64::DEFINITION);
}

fn sample_state() -> ControllerState {
    ControllerState {
        header: Header { stamp: Time { sec: 12, nanosec: 345 }, frame_id: "feed".into() },
        controller: "mrac".into(),
        mrac_structure: "paper".into(),
        reference: 0.05,
        position: 0.049,
        tracking_error: 0.001,
        model_error: f64::NAN,
        command: -10.0,
        saturated: true,
        theta: vec![1.0, -2.0, 3.5],
        rho: 0.5,
        cycle: u64::MAX,
        ..Default::default()
    }
}

#[test]
fn serialisation_round_trips_and_layout_is_cdr() {
    let mut cmd = DriveCommand { header: Header { stamp: Time { sec: 1, nanosec: 2 }, frame_id: "ab".into() }, voltage: 1.5, planned_voltage: vec![] };
    let bytes = to_cdr(&cmd);
    // header | sec | nanosec | len 3 | 'a' 'b' 0 | pad | 1.5 | no plan
    assert_eq!(
        bytes,
        [0, 1, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0, 3, 0, 0, 0, b'a', b'b', 0, 0, 0, 0, 0, 0, 0, 0, 0xf8, 0x3f, 0, 0, 0, 0]
    );
    assert_eq!(from_cdr_exact::<DriveCommand>(&bytes).unwrap(), cmd);
    cmd.planned_voltage = vec![2.0];
    let bytes = to_cdr(&cmd);
    // ... | 1.5 | len 1 | pad | 2.0
    assert_eq!(bytes[28..], [1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0x40]);
    assert_eq!(from_cdr_exact::<DriveCommand>(&bytes).unwrap(), cmd);

    let state = sample_state();
    let mut buf = Vec::new();
    to_cdr_into(&state, &mut buf);
    let cap = buf.capacity();
    to_cdr_into(&state, &mut buf);
    assert_eq!(buf.capacity(), cap, "buffer reused");
    assert_eq!(buf, to_cdr(&state));
    let back: ControllerState = from_cdr(&buf).unwrap();
    assert!(back.model_error.is_nan());
    assert_eq!(to_cdr(&back), buf);

    let ev = ParameterEvent {
        node: "/feed_controller".into(),
        changed_parameters: vec![Parameter {
            name: "controller".into(),
            value: ParameterValue { r#type: ParameterValue::STRING, string_value: "mrac".into(), byte_array_value: vec![1, 255], ..Default::default() },
        }],
        ..Default::default()
    };
    assert_eq!(from_cdr::<ParameterEvent>(&to_cdr(&ev)).unwrap(), ev);
}

#[test]
fn every_strict_prefix_is_refused() {
    let bytes = to_cdr(&sample_state());
    for n in 0..bytes.len() {
        match from_cdr::<ControllerState>(&bytes[..n]) {
            Err(CdrError::MissingHeader { .. }) if n < 4 => {}
            Err(CdrError::Truncated { .. }) if n >= 4 => {}
            other => panic!("prefix of {n} bytes: {other:?}"),
        }
    }
}

#[test]
fn malformed_bytes_are_typed_errors() {
    let mut bytes = to_cdr(&sample_state());
    let mut bad = bytes.clone();
    bad[1] = 0x07;
    assert!(matches!(from_cdr::<ControllerState>(&bad), Err(CdrError::UnsupportedEncapsulation { found: [0, 7] })));
    // trailing junk: accepted by from_cdr (rclpy produces it), refused by from_cdr_exact
    bytes.extend_from_slice(&[9, 9, 9]);
    assert!(from_cdr::<ControllerState>(&bytes).is_ok());
    assert!(matches!(from_cdr_exact::<ControllerState>(&bytes), Err(CdrError::TrailingBytes { count: 3, .. })));
    let mut b = to_cdr(&DriveCommand::default());
    b.truncate(4);
    assert!(matches!(from_cdr::<DriveCommand>(&b), Err(CdrError::Truncated { .. })));
    // a bool that is neither 0 nor 1
    let mut badbool = to_cdr(&ParameterValue { bool_value: true, ..Default::default() });
    badbool[5] = 2; // type (uint8) at payload 0, bool_value at payload 1
    assert!(matches!(from_cdr::<ParameterValue>(&badbool), Err(CdrError::Invalid { .. })));
    // a string that is not UTF-8
    let mut h = to_cdr(&Header { stamp: Time::default(), frame_id: "ab".into() });
    h[16] = 0xff;
    assert!(matches!(from_cdr::<Header>(&h), Err(CdrError::Invalid { .. })));
    // a sequence length far beyond the data
    let mut js = to_cdr(&JointState::default());
    let at = 4 + 16; // name count after stamp, empty frame_id and padding
    js[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
    assert!(matches!(from_cdr::<JointState>(&js), Err(CdrError::Truncated { .. })));
}

#[test]
fn big_endian_cdr_is_read_too() {
    let be = [0u8, 0, 0, 0, 0x3f, 0xf8, 0, 0, 0, 0, 0, 0];
    assert_eq!(from_cdr::<Float64>(&be).unwrap(), Float64 { data: 1.5 });
}
