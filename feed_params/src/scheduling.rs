//! The two rows a real-time node adds to its table, as ros2_control's controller_manager has them:
//! where its threads run and at which real-time priority. One definition for every node, so the
//! descriptions and ranges cannot drift apart; the node shell applies them at start-up.

use crate::{ParamSpec, Range, Value};

/// Pin every thread of the node (DDS receive and send included) to this CPU.
pub const CPU_AFFINITY: ParamSpec = ParamSpec {
    name: "cpu_affinity",
    default: Value::Integer(-1),
    range: Range::Integer { min: -1, max: 1023 },
    unit: "",
    description: "pin every thread of the node, DDS threads included, to this CPU (-1 = no pinning): nodes of one loop on one CPU \
                  hand messages over without waking an idle core",
    runtime: false,
};

/// SCHED_FIFO priority for every thread of the node.
pub const THREAD_PRIORITY: ParamSpec = ParamSpec {
    name: "thread_priority",
    default: Value::Integer(0),
    range: Range::Integer { min: 0, max: 99 },
    unit: "",
    description: "run every thread of the node under SCHED_FIFO at this priority (0 = normal scheduling); needs root or \
                  CAP_SYS_NICE, else the node warns and runs on",
    runtime: false,
};
