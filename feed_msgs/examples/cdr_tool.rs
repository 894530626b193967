//! JSON <-> CDR hex for every message type of feed_msgs, for cross-checks against rclpy.
//!
//! ```text
//! cdr_tool encode   TYPE    JSON on stdin      -> CDR hex on stdout
//! cdr_tool decode   TYPE    CDR hex on stdin   -> JSON on stdout (bytes after the message ignored)
//! cdr_tool decode-exact TYPE CDR hex on stdin  -> JSON; bytes after the message are an error
//! cdr_tool reencode TYPE    CDR hex on stdin   -> CDR hex of the decoded value (keeps NaN)
//! cdr_tool hash     TYPE    -> RIHS01 type hash
//! cdr_tool schema   TYPE    -> rosbag2 ros2msg schema text
//! cdr_tool types            -> the known type names
//! ```
//! TYPE is `pkg/msg/Type`. Exit status 2 on bad usage, 1 on bad input (message on stderr).

use std::io::Read;
use std::process::ExitCode;

use feed_msgs::{action::*, builtin_interfaces::*, msg::*, rcl_interfaces::*, rosgraph_msgs::*, sensor_msgs::*, std_msgs::*};
use feed_msgs::{from_cdr, from_cdr_exact, to_cdr, RosMessage, KNOWN_TYPES};

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn unhex(s: &str) -> Result<Vec<u8>, String> {
    let s: String = s.chars().filter(|c| !c.is_whitespace()).collect();
    if s.len() % 2 != 0 {
        return Err(format!("odd number of hex digits ({})", s.len()));
    }
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).map_err(|e| format!("bad hex at {i}: {e}")))
        .collect()
}

fn run<T: RosMessage>(cmd: &str, input: &str) -> Result<String, String> {
    Ok(match cmd {
        "encode" => {
            let v: T = serde_json::from_str(input).map_err(|e| format!("JSON for {}: {e}", T::TYPE_NAME))?;
            hex(&to_cdr(&v))
        }
        "decode" => {
            let v: T = from_cdr(&unhex(input)?).map_err(|e| e.to_string())?;
            serde_json::to_string(&v).map_err(|e| e.to_string())?
        }
        "decode-exact" => {
            let v: T = from_cdr_exact(&unhex(input)?).map_err(|e| e.to_string())?;
            serde_json::to_string(&v).map_err(|e| e.to_string())?
        }
        "reencode" => {
            let v: T = from_cdr(&unhex(input)?).map_err(|e| e.to_string())?;
            hex(&to_cdr(&v))
        }
        "hash" => T::type_hash().to_string(),
        "schema" => T::schema_text(),
        other => return Err(format!("unknown command {other:?}")),
    })
}

fn dispatch(cmd: &str, ty: &str, input: &str) -> Option<Result<String, String>> {
    macro_rules! by_name {
        ($($t:ty),*) => { $( if ty == <$t>::TYPE_NAME { return Some(run::<$t>(cmd, input)); } )* };
    }
    by_name!(
        Time, Header, Float64, JointState, Clock, Log, ParameterEvent, Parameter, ParameterValue,
        ReferenceProfile, DriveCommand, ControllerState, DrillCycleGoal, DrillCycleResult, DrillCycleFeedback
    );
    None
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.as_slice() {
        [c] if c == "types" => {
            for t in KNOWN_TYPES {
                println!("{t}");
            }
            ExitCode::SUCCESS
        }
        [cmd, ty] => {
            let mut input = String::new();
            if matches!(cmd.as_str(), "encode" | "decode" | "decode-exact" | "reencode") {
                if let Err(e) = std::io::stdin().read_to_string(&mut input) {
                    eprintln!("cdr_tool: reading stdin: {e}");
                    return ExitCode::FAILURE;
                }
            }
            match dispatch(cmd, ty, &input) {
                None => {
                    eprintln!("cdr_tool: unknown type {ty:?} (see `cdr_tool types`)");
                    ExitCode::from(2)
                }
                Some(Ok(out)) => {
                    print!("{out}");
                    ExitCode::SUCCESS
                }
                Some(Err(e)) => {
                    eprintln!("cdr_tool: {e}");
                    ExitCode::FAILURE
                }
            }
        }
        _ => {
            eprintln!("usage: cdr_tool encode|decode|decode-exact|reencode|hash|schema TYPE  (stdin: JSON or CDR hex) | cdr_tool types");
            ExitCode::from(2)
        }
    }
}
