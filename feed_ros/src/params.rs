//! The node's parameters, served from its `ParamTable` on the six rcl_interfaces services.
//!
//! ros2-client's own parameter services describe every parameter as "(description missing, not
//! implemented)" with no range, and NodeOptions offers no way to supply descriptors. So the shell
//! turns them off (`NodeOptions::start_parameter_services(false)`), creates the six servers itself
//! with `ServiceMapping::Enhanced` under the same names (`<node>/get_parameters`, ...), and
//! publishes `/parameter_events` itself.

use crate::clock::NodeClock;
use crate::logging::Logger;
use feed_params::{ParamError, ParamSet, ParamSpec, ParamTable, ParamType, Range, Value};
use futures::StreamExt;
use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces as rcl;
use ros2_client::{MatchedReaders, Message, ParameterValue, Publisher, RmwRequestId, Server};
use std::borrow::Cow;

/// The node's whole-configuration check (its config builder).
pub(crate) type Validator = dyn Fn(&ParamSet) -> Result<(), String> + Send + Sync;

pub(crate) const USE_SIM_TIME: &str = "use_sim_time";

/// The row the shell adds when the node's table has no `use_sim_time`.
static USE_SIM_TIME_SPEC: ParamSpec = ParamSpec {
    name: USE_SIM_TIME,
    default: Value::Bool(false),
    range: Range::Any,
    unit: "",
    description: "Use the simulated time of /clock (rosgraph_msgs/Clock) instead of the system clock",
    runtime: true,
};

/// Parameter values plus the shell's own `use_sim_time`.
#[derive(Clone, Debug)]
pub(crate) struct ParamState {
    pub set: ParamSet,
    pub use_sim_time: bool,
}

/// Why a set of changes was refused.
#[derive(Debug, PartialEq)]
pub(crate) enum Refusal {
    /// A single parameter: unknown, read-only, wrong type or out of range.
    Param(String),
    /// The node's configuration builder refused the candidate set as a whole.
    Invalid(String),
}

impl Refusal {
    pub fn reason(self) -> String {
        match self {
            Refusal::Param(r) | Refusal::Invalid(r) => r,
        }
    }
}

pub(crate) struct ParamCore {
    pub table: &'static ParamTable,
    validate: Box<Validator>,
    /// The table has no `use_sim_time`: the shell serves it.
    own_sim_time: bool,
}

/// Converts a ROS parameter value; integer arrays become double arrays (`ros2 param set poles
/// "[-1, -2]"` sends integers). Types the tables never use are refused with the reason.
/// `1e-05`, `-2E+20`: digits, an exponent, no `.`, as Python's `str(float)` prints small and
/// large numbers and YAML 1.1 (PyYAML) reads back as a string.
fn is_yaml11_unread_float(s: &str) -> bool {
    let body = s.strip_prefix(['-', '+']).unwrap_or(s);
    match body.split_once(['e', 'E']) {
        Some((mantissa, exponent)) => {
            let exponent = exponent.strip_prefix(['-', '+']).unwrap_or(exponent);
            !mantissa.is_empty()
                && mantissa.bytes().all(|b| b.is_ascii_digit())
                && !exponent.is_empty()
                && exponent.bytes().all(|b| b.is_ascii_digit())
        }
        None => false,
    }
}

/// The one choice of `spec` that YAML 1.1 (PyYAML) reads as `b` (`off`/`no`/`n`/`false` or
/// `on`/`yes`/`y`/`true`, any case), if there is exactly one.
fn yaml11_bool_choice(spec: &ParamSpec, b: bool) -> Option<&'static str> {
    const TRUE: [&str; 4] = ["on", "yes", "y", "true"];
    const FALSE: [&str; 4] = ["off", "no", "n", "false"];
    let Range::OneOf(choices) = spec.range else { return None };
    let words = if b { TRUE } else { FALSE };
    let mut matching = choices.iter().copied().filter(|c| words.contains(&c.to_ascii_lowercase().as_str()));
    match (matching.next(), matching.next()) {
        (Some(word), None) => Some(word),
        _ => None,
    }
}

pub(crate) fn from_ros(spec: &ParamSpec, v: &ParameterValue) -> Result<Value, String> {
    let other = |got: &str| {
        Err(format!("wrong type for {}: expected {}, got {got}", spec.name, spec.param_type().ros_name()))
    };
    Ok(match v {
        ParameterValue::NotSet => {
            return Err(format!("{} cannot be unset: it is declared by the node", spec.name))
        }
        // The same loader reads a dumped `'off'` back as YAML 1.1's boolean false: a choice
        // parameter with exactly one YAML 1.1 word for that boolean among its choices takes it.
        ParameterValue::Boolean(b) if spec.param_type() == ParamType::String => match yaml11_bool_choice(spec, *b) {
            Some(word) => Value::string(word),
            None => return other(&format!("bool ({b})")),
        },
        ParameterValue::Boolean(b) => Value::Bool(*b),
        ParameterValue::Integer(i) => Value::Integer(*i),
        ParameterValue::Double(d) => Value::Double(*d),
        // rclpy's params-file loader (`ros2 param load`) sends every value through
        // `yaml.safe_load(str(value))`, and YAML 1.1 reads `1e-05` (how Python prints 0.00001)
        // as a string. Only that footprint is taken for a double: a number with an exponent and
        // no decimal point, which YAML 1.1 never reads as a float. Any other string ("1.0",
        // "fast") stays a wrong type.
        ParameterValue::String(s) if spec.param_type() == ParamType::Double && is_yaml11_unread_float(s) => {
            match s.parse::<f64>() {
                Ok(d) if d.is_finite() => Value::Double(d),
                _ => return other(&format!("string ({s})")),
            }
        }
        ParameterValue::String(s) => Value::string(s.clone()),
        ParameterValue::DoubleArray(a) => Value::DoubleArray(Cow::Owned(a.clone())),
        ParameterValue::IntegerArray(a) => Value::DoubleArray(Cow::Owned(a.iter().map(|i| *i as f64).collect())),
        // An empty list has no element type: rclpy's `Parameter.Type.from_parameter_value([])`
        // (what `ros2 param load` and `ros2 param set x "[]"` use) says BYTE_ARRAY, YAML parsers
        // BOOL or STRING arrays. For an array parameter it is the empty array.
        ParameterValue::ByteArray(a) if a.is_empty() && spec.param_type() == ParamType::DoubleArray => {
            Value::DoubleArray(Cow::Owned(vec![]))
        }
        ParameterValue::BooleanArray(a) if a.is_empty() && spec.param_type() == ParamType::DoubleArray => {
            Value::DoubleArray(Cow::Owned(vec![]))
        }
        ParameterValue::StringArray(a) if a.is_empty() && spec.param_type() == ParamType::DoubleArray => {
            Value::DoubleArray(Cow::Owned(vec![]))
        }
        ParameterValue::ByteArray(_) => return other("byte array"),
        ParameterValue::BooleanArray(_) => return other("bool array"),
        ParameterValue::StringArray(_) => return other("string array"),
    })
}

pub(crate) fn to_ros(v: &Value) -> ParameterValue {
    match v {
        Value::Bool(b) => ParameterValue::Boolean(*b),
        Value::Integer(i) => ParameterValue::Integer(*i),
        Value::Double(d) => ParameterValue::Double(*d),
        Value::String(s) => ParameterValue::String(s.to_string()),
        Value::DoubleArray(a) => ParameterValue::DoubleArray(a.to_vec()),
    }
}

fn ros_type(t: ParamType) -> u8 {
    match t {
        ParamType::Bool => raw::ParameterType::BOOL,
        ParamType::Integer => raw::ParameterType::INTEGER,
        ParamType::Double => raw::ParameterType::DOUBLE,
        ParamType::String => raw::ParameterType::STRING,
        ParamType::DoubleArray => raw::ParameterType::DOUBLE_ARRAY,
    }
}

/// The descriptor `describe_parameters` returns for a table row: description (with the unit),
/// type, read-only (not changeable at run time), the numeric range as FloatingPointRange or
/// IntegerRange (step 0 = continuous), and the range in words as additional_constraints.
///
/// A FloatingPointRange is inclusive at both ends (rcl_interfaces), so only a closed range is
/// sent as one. A range open at its lower end, such as `rate_hz` (0, 20000], has none: sent
/// from 0.0 it told tools 0 was allowed while the node refuses it, and sent from the next double
/// above 0 (5e-324) it would name a value no configuration can use. Its exact rule is in
/// additional_constraints instead.
pub fn descriptor(spec: &ParamSpec) -> raw::ParameterDescriptor {
    let description = if spec.unit.is_empty() {
        spec.description.to_string()
    } else {
        format!("{} [{}]", spec.description, spec.unit)
    };
    let (floating_point_range, integer_range) = match spec.range {
        Range::Double { min, max } => (vec![raw::FloatingPointRange { from_value: min, to_value: max, step: 0.0 }], vec![]),
        Range::Integer { min, max } => (vec![], vec![raw::IntegerRange { from_value: min, to_value: max, step: 0 }]),
        _ => (vec![], vec![]),
    };
    let additional_constraints = match (spec.range, spec.param_type()) {
        (Range::Any, ParamType::Double | ParamType::DoubleArray) => "any finite value".to_string(),
        (Range::Any, _) => String::new(),
        (Range::DoubleAbove { min, max }, _) => {
            format!("({min:?}, {max:?}]: strictly greater than {min:?} and at most {max:?}")
        }
        (r, _) => r.to_string(),
    };
    raw::ParameterDescriptor {
        name: spec.name.to_string(),
        r#type: ros_type(spec.param_type()),
        description,
        additional_constraints,
        read_only: !spec.runtime,
        dynamic_typing: false,
        floating_point_range,
        integer_range,
    }
}

impl ParamCore {
    pub fn new(table: &'static ParamTable, validate: Box<Validator>) -> ParamCore {
        ParamCore { table, validate, own_sim_time: table.spec(USE_SIM_TIME).is_none() }
    }

    pub fn initial(&self) -> ParamState {
        ParamState { set: ParamSet::defaults(self.table), use_sim_time: false }
    }

    fn spec(&self, name: &str) -> Option<&'static ParamSpec> {
        match self.table.spec(name) {
            Some(s) => Some(s),
            None if self.own_sim_time && name == USE_SIM_TIME => Some(&USE_SIM_TIME_SPEC),
            None => None,
        }
    }

    /// Every parameter name, in table order, then `use_sim_time` if the shell adds it.
    pub fn names(&self) -> Vec<&'static str> {
        let mut names: Vec<&'static str> = self.table.params.iter().map(|p| p.name).collect();
        if self.own_sim_time {
            names.push(USE_SIM_TIME);
        }
        names
    }

    pub fn get(&self, st: &ParamState, name: &str) -> Option<Value> {
        if self.own_sim_time && name == USE_SIM_TIME {
            return Some(Value::Bool(st.use_sim_time));
        }
        st.set.get(name).cloned()
    }

    pub fn describe(&self, name: &str) -> raw::ParameterDescriptor {
        match self.spec(name) {
            Some(spec) => descriptor(spec),
            None => raw::ParameterDescriptor {
                name: name.to_string(),
                r#type: raw::ParameterType::NOT_SET,
                description: format!("{} has no parameter named '{name}'", self.table.node),
                additional_constraints: String::new(),
                read_only: true,
                dynamic_typing: false,
                floating_point_range: vec![],
                integer_range: vec![],
            },
        }
    }

    /// ListParameters with rclcpp's semantics: no prefixes lists the names with fewer than `depth`
    /// dots (0 = any); otherwise names equal to a prefix or below `prefix.` within `depth` levels.
    pub fn list(&self, prefixes: &[String], depth: u64) -> rcl::ListParametersResult {
        let within = |s: &str| depth == 0 || (s.matches('.').count() as u64) < depth;
        let mut out = rcl::ListParametersResult { names: vec![], prefixes: vec![] };
        for name in self.names() {
            let listed = (prefixes.is_empty() && within(name))
                || prefixes.iter().any(|p| {
                    name == p
                        || name
                            .strip_prefix(p.as_str())
                            .and_then(|rest| rest.strip_prefix('.'))
                            .is_some_and(|rest| within(&format!(".{rest}")))
                });
            if listed {
                out.names.push(name.to_string());
                if let Some((ns, _)) = name.rsplit_once('.') {
                    if !out.prefixes.iter().any(|p| p == ns) {
                        out.prefixes.push(ns.to_string());
                    }
                }
            }
        }
        out
    }

    /// Applies `changes` in order to a copy of `st`, then validates the whole candidate with the
    /// node's config builder. `runtime` refuses read-only rows. `st` itself never changes.
    pub fn apply(&self, st: &ParamState, changes: &[(String, Value)], runtime: bool) -> Result<ParamState, Refusal> {
        let mut cand = st.clone();
        for (name, value) in changes {
            if self.own_sim_time && name == USE_SIM_TIME {
                cand.use_sim_time = match USE_SIM_TIME_SPEC.check(value).map_err(Refusal::Param)? {
                    Value::Bool(b) => b,
                    _ => unreachable!("check returns the spec's type"),
                };
                continue;
            }
            if runtime && self.unchanged_read_only(&cand.set, name, value) {
                // Setting a read-only parameter to the value it has changes nothing: accepted, so
                // that `ros2 param dump` then `ros2 param load` of the same file loads cleanly.
                continue;
            }
            let r = if runtime { cand.set.set_at_runtime(name, value) } else { cand.set.set(name, value) };
            r.map_err(|e: ParamError| Refusal::Param(e.to_string()))?;
        }
        if !self.own_sim_time {
            if let Some(Value::Bool(b)) = cand.set.get(USE_SIM_TIME) {
                cand.use_sim_time = *b;
            }
        }
        (self.validate)(&cand.set).map_err(Refusal::Invalid)?;
        Ok(cand)
    }

    fn unchanged_read_only(&self, set: &ParamSet, name: &str, value: &Value) -> bool {
        match self.table.spec(name) {
            Some(spec) if !spec.runtime => spec.check(value).ok().as_ref() == set.get(name),
            _ => false,
        }
    }

    /// `apply` for raw ROS values from a service request.
    pub fn apply_ros(&self, st: &ParamState, params: &[raw::Parameter]) -> Result<ParamState, Refusal> {
        let mut changes = Vec::with_capacity(params.len());
        for p in params {
            let Some(spec) = self.spec(&p.name) else {
                return Err(Refusal::Param(
                    ParamError::Unknown { node: self.table.node, name: p.name.clone() }.to_string(),
                ));
            };
            let value = from_ros(spec, &ParameterValue::from(p.value.clone())).map_err(Refusal::Param)?;
            changes.push((p.name.clone(), value));
        }
        self.apply(st, &changes, true)
    }

    /// The names whose values differ between two states, with the new values.
    pub fn diff(&self, old: &ParamState, new: &ParamState) -> Vec<(&'static str, Value, Value)> {
        self.names()
            .into_iter()
            .filter_map(|n| {
                let (a, b) = (self.get(old, n)?, self.get(new, n)?);
                (a != b).then_some((n, a, b))
            })
            .collect()
    }
}

/// The six servers and the /parameter_events writer, owned by the parameter task.
pub(crate) struct ParamServers {
    pub get: Server<rcl::GetParametersRequest, rcl::GetParametersResponse>,
    pub get_types: Server<rcl::GetParameterTypesRequest, rcl::GetParameterTypesResponse>,
    pub set: Server<rcl::SetParametersRequest, rcl::SetParametersResponse>,
    pub set_atomically: Server<rcl::SetParametersRequest, rcl::SetParametersAtomicallyResponse>,
    pub list: Server<rcl::ListParametersRequest, rcl::ListParametersResponse>,
    pub describe: Server<rcl::DescribeParametersRequest, rcl::DescribeParametersResponse>,
    pub events: Publisher<raw::ParameterEvent>,
}

pub(crate) struct ParamTask {
    pub core: std::sync::Arc<ParamCore>,
    pub state: ParamState,
    pub tx: tokio::sync::watch::Sender<ParamSet>,
    pub clock: NodeClock,
    pub logger: Logger,
    pub node_fq_name: String,
    /// The node's writers' matched readers: a reply waits for the client's (`respond`).
    pub matched: MatchedReaders,
    /// Held from validating a request to delivering its set ([`ParamTask::apply_and_commit`]).
    pub commit_gate: CommitGate,
}

/// A lock the parameter service holds from validating a request to delivering the accepted set
/// (`NodeShell::param_commit_gate`). A node whose validation depends on state of its own that
/// something else may change meanwhile (feed_controller: a drill cycle accepted while a switch of
/// law is being checked against "no cycle runs") takes it around that change and then looks
/// for a set delivered meanwhile: the two cannot interleave.
pub type CommitGate = std::sync::Arc<std::sync::Mutex<()>>;

fn event(stamp: feed_msgs::builtin_interfaces::Time, node: &str) -> raw::ParameterEvent {
    raw::ParameterEvent {
        stamp: crate::clock::to_ros2_client(stamp),
        node: node.to_string(),
        new_parameters: vec![],
        changed_parameters: vec![],
        deleted_parameters: vec![],
    }
}

fn raw_param(name: &str, v: &Value) -> raw::Parameter {
    raw::Parameter { name: name.to_string(), value: to_ros(v).into() }
}

impl ParamTask {
    /// Validates `params` against the current state and commits the result, under the commit gate.
    fn apply_and_commit(&mut self, servers: &ParamServers, params: &[raw::Parameter]) -> Result<(), Refusal> {
        let gate = std::sync::Arc::clone(&self.commit_gate);
        // A poisoned gate only means a holder panicked; the state it guards is the ParamSet, whole.
        let _held = gate.lock().unwrap_or_else(|p| p.into_inner());
        let new = self.core.apply_ros(&self.state, params)?;
        self.commit(servers, new);
        Ok(())
    }

    /// Commits an accepted state: logs and publishes the changes, delivers the new ParamSet if the
    /// table's values changed, and follows `use_sim_time`.
    fn commit(&mut self, servers: &ParamServers, new: ParamState) {
        let changes = self.core.diff(&self.state, &new);
        let mut ev = event(self.clock.now(), &self.node_fq_name);
        for (name, old, value) in &changes {
            self.logger.info(&format!("parameter {name}: {old} -> {value}"));
            ev.changed_parameters.push(raw_param(name, value));
        }
        let table_changed = changes.iter().any(|(n, ..)| self.core.table.spec(n).is_some());
        self.clock.set_use_sim_time(new.use_sim_time);
        self.state = new;
        if table_changed {
            self.tx.send_replace(self.state.set.clone());
        }
        if !ev.changed_parameters.is_empty() {
            if let Err(e) = servers.events.publish(ev) {
                self.logger.warn(&format!("cannot publish /parameter_events: {e}"));
            }
        }
    }

    fn refused(&self, what: &[raw::Parameter], r: Refusal) -> String {
        let names: Vec<&str> = what.iter().map(|p| p.name.as_str()).collect();
        let reason = r.reason();
        self.logger.warn(&format!("refused to set {}: {reason}", names.join(", ")));
        reason
    }

    /// Publishes the declaration of every parameter (as rclcpp does on declare).
    pub fn announce(&self, servers: &ParamServers) {
        let mut ev = event(self.clock.now(), &self.node_fq_name);
        for name in self.core.names() {
            if let Some(v) = self.core.get(&self.state, name) {
                ev.new_parameters.push(raw_param(name, &v));
            }
        }
        if let Err(e) = servers.events.publish(ev) {
            self.logger.warn(&format!("cannot publish /parameter_events: {e}"));
        }
    }

    /// Sends `resp` to the client of request `id` once `server`'s response writer has matched
    /// that client ([`crate::replies`]: a reply written before is lost for good).
    async fn respond<Req: Message + 'static, Resp: Message + 'static>(&self, server: &Server<Req, Resp>, id: RmwRequestId, resp: Resp, what: &str) {
        if !crate::replies::client_matched(&self.matched, server.response_writer_guid(), id).await {
            self.logger.debug(&format!("{what}: the client's response reader is not matched after {:?}; replying anyway", crate::replies::CLIENT_MATCH_WAIT));
        }
        if let Err(e) = server.async_send_response(id, resp).await {
            self.logger.warn(&format!("{what} response: {e}"));
        }
    }

    /// Serves requests one at a time until the task is aborted.
    pub async fn run(mut self, servers: ParamServers) {
        let mut get = servers.get.receive_request_stream();
        let mut get_types = servers.get_types.receive_request_stream();
        let mut set = servers.set.receive_request_stream();
        let mut set_atomically = servers.set_atomically.receive_request_stream();
        let mut list = servers.list.receive_request_stream();
        let mut describe = servers.describe.receive_request_stream();
        loop {
            tokio::select! {
                Some(r) = get.next() => match r {
                    Ok((id, req)) => {
                        let values = req.names.iter()
                            .map(|n| self.core.get(&self.state, n).map_or(ParameterValue::NotSet, |v| to_ros(&v)).into())
                            .collect();
                        let resp = rcl::GetParametersResponse { values };
                        self.respond(&servers.get, id, resp, "get_parameters").await;
                    }
                    Err(e) => self.logger.warn(&format!("get_parameters request: {e}")),
                },
                Some(r) = get_types.next() => match r {
                    Ok((id, req)) => {
                        let values = req.names.iter()
                            .map(|n| self.core.spec(n).map_or(raw::ParameterType::NOT_SET, |s| ros_type(s.param_type())))
                            .collect();
                        let resp = rcl::GetParameterTypesResponse { values };
                        self.respond(&servers.get_types, id, resp, "get_parameter_types").await;
                    }
                    Err(e) => self.logger.warn(&format!("get_parameter_types request: {e}")),
                },
                Some(r) = set.next() => match r {
                    Ok((id, req)) => {
                        // As rclcpp: each parameter on its own, in order, each seeing the ones before.
                        let mut results = Vec::with_capacity(req.parameter.len());
                        for p in &req.parameter {
                            let one = std::slice::from_ref(p);
                            let result = match self.apply_and_commit(&servers, one) {
                                Ok(()) => raw::SetParametersResult { successful: true, reason: String::new() },
                                Err(r) => raw::SetParametersResult { successful: false, reason: self.refused(one, r) },
                            };
                            results.push(result);
                        }
                        let resp = rcl::SetParametersResponse { results };
                        self.respond(&servers.set, id, resp, "set_parameters").await;
                    }
                    Err(e) => self.logger.warn(&format!("set_parameters request: {e}")),
                },
                Some(r) = set_atomically.next() => match r {
                    Ok((id, req)) => {
                        let result = match self.apply_and_commit(&servers, &req.parameter) {
                            Ok(()) => raw::SetParametersResult { successful: true, reason: String::new() },
                            Err(r) => raw::SetParametersResult { successful: false, reason: self.refused(&req.parameter, r) },
                        };
                        let resp = rcl::SetParametersAtomicallyResponse { result };
                        self.respond(&servers.set_atomically, id, resp, "set_parameters_atomically").await;
                    }
                    Err(e) => self.logger.warn(&format!("set_parameters_atomically request: {e}")),
                },
                Some(r) = list.next() => match r {
                    Ok((id, req)) => {
                        let resp = rcl::ListParametersResponse { result: self.core.list(&req.prefixes, req.depth) };
                        self.respond(&servers.list, id, resp, "list_parameters").await;
                    }
                    Err(e) => self.logger.warn(&format!("list_parameters request: {e}")),
                },
                Some(r) = describe.next() => match r {
                    Ok((id, req)) => {
                        let values = req.names.iter().map(|n| self.core.describe(n)).collect();
                        let resp = rcl::DescribeParametersResponse { values };
                        self.respond(&servers.describe, id, resp, "describe_parameters").await;
                    }
                    Err(e) => self.logger.warn(&format!("describe_parameters request: {e}")),
                },
                else => break,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    static TABLE: ParamTable = ParamTable {
        node: "t",
        params: &[
            ParamSpec {
                name: "rate_hz",
                default: Value::Double(1000.0),
                range: Range::DoubleAbove { min: 0.0, max: 20000.0 },
                unit: "Hz",
                description: "loop rate",
                runtime: false,
            },
            ParamSpec {
                name: "gain",
                default: Value::Double(1.0),
                range: Range::Double { min: 0.0, max: 10.0 },
                unit: "",
                description: "gain",
                runtime: true,
            },
            ParamSpec {
                name: "friction.coulomb",
                default: Value::Double(0.2),
                range: Range::Any,
                unit: "V",
                description: "coulomb",
                runtime: true,
            },
            ParamSpec {
                name: "steps",
                default: Value::Integer(3),
                range: Range::Integer { min: 1, max: 9 },
                unit: "",
                description: "steps",
                runtime: true,
            },
            ParamSpec {
                name: "theta",
                default: Value::DoubleArray(Cow::Borrowed(&[1.0])),
                range: Range::DoubleArray { min_len: 0, max_len: 4, min: -5.0, max: 5.0 },
                unit: "",
                description: "theta",
                runtime: true,
            },
        ],
    };

    fn core() -> ParamCore {
        ParamCore::new(
            &TABLE,
            Box::new(|p: &ParamSet| {
                if p.f64("gain") * p.f64("friction.coulomb") > 1.0 {
                    Err("gain * friction.coulomb must be <= 1".into())
                } else {
                    Ok(())
                }
            }),
        )
    }

    fn rp(name: &str, v: ParameterValue) -> raw::Parameter {
        raw::Parameter { name: name.into(), value: v.into() }
    }

    #[test]
    fn runtime_sets_are_checked_then_validated_whole() {
        let c = core();
        let st = c.initial();
        let ok = c.apply_ros(&st, &[rp("gain", ParameterValue::Integer(2))]).unwrap();
        assert_eq!(ok.set.f64("gain"), 2.0);
        for (p, needle) in [
            (rp("gain", ParameterValue::String("x".into())), "wrong type"),
            (rp("gain", ParameterValue::Double(11.0)), "out of range"),
            (rp("rate_hz", ParameterValue::Double(5.0)), "cannot be changed while the node runs"),
            (rp("nope", ParameterValue::Double(5.0)), "no parameter named 'nope'"),
            (rp("gain", ParameterValue::NotSet), "cannot be unset"),
            (rp("gain", ParameterValue::StringArray(vec![])), "got string array"),
            (rp("friction.coulomb", ParameterValue::Double(0.9)), ""),
        ] {
            let r = c.apply_ros(&ok, std::slice::from_ref(&p));
            if needle.is_empty() {
                assert_eq!(r.unwrap_err(), Refusal::Invalid("gain * friction.coulomb must be <= 1".into()));
            } else {
                let reason = r.unwrap_err().reason();
                assert!(reason.contains(needle), "{}: {reason}", p.name);
            }
        }
        // atomically: all or nothing
        let r = c.apply_ros(&st, &[rp("gain", ParameterValue::Double(3.0)), rp("steps", ParameterValue::Integer(0))]);
        assert!(r.is_err());
        assert_eq!(st.set.f64("gain"), 1.0);
    }

    #[test]
    fn use_sim_time_is_served_by_the_shell() {
        let c = core();
        let st = c.initial();
        assert_eq!(c.names().last(), Some(&USE_SIM_TIME));
        let on = c.apply_ros(&st, &[rp(USE_SIM_TIME, ParameterValue::Boolean(true))]).unwrap();
        assert!(on.use_sim_time);
        assert!(c.diff(&st, &on).iter().any(|(n, ..)| *n == USE_SIM_TIME));
        let e = c.apply_ros(&st, &[rp(USE_SIM_TIME, ParameterValue::Integer(1))]).unwrap_err().reason();
        assert!(e.contains("expected bool"), "{e}");
    }

    #[test]
    fn descriptors_carry_table_facts() {
        let c = core();
        let d = c.describe("rate_hz");
        assert_eq!(d.description, "loop rate [Hz]");
        assert!(d.read_only);
        assert_eq!(d.r#type, raw::ParameterType::DOUBLE);
        assert!(d.floating_point_range.is_empty(), "an open range is no inclusive FloatingPointRange");
        assert_eq!(d.additional_constraints, "(0.0, 20000.0]: strictly greater than 0.0 and at most 20000.0");
        let d = c.describe("gain");
        assert_eq!((d.floating_point_range[0].from_value, d.floating_point_range[0].to_value), (0.0, 10.0));
        let d = c.describe("steps");
        assert_eq!((d.integer_range[0].from_value, d.integer_range[0].to_value), (1, 9));
        assert!(!d.read_only);
        assert_eq!(c.describe("nope").r#type, raw::ParameterType::NOT_SET);
    }

    /// What describe_parameters sends is what set_parameters does: a FloatingPointRange or
    /// IntegerRange is inclusive, so each bound must be accepted and the next value outside it
    /// refused, for every row of the table.
    #[test]
    fn every_described_range_is_the_one_set_enforces() {
        for spec in TABLE.params {
            let d = descriptor(spec);
            let verdict = |v: Value| spec.check(&v).is_ok();
            for r in &d.floating_point_range {
                assert!(verdict(Value::Double(r.from_value)) && verdict(Value::Double(r.to_value)), "{}", spec.name);
                assert!(!verdict(Value::Double(r.from_value.next_down())), "{}", spec.name);
                assert!(!verdict(Value::Double(r.to_value.next_up())), "{}", spec.name);
            }
            for r in &d.integer_range {
                assert!(verdict(Value::Integer(r.from_value)) && verdict(Value::Integer(r.to_value)), "{}", spec.name);
                assert!(!verdict(Value::Integer(r.from_value - 1)) && !verdict(Value::Integer(r.to_value + 1)), "{}", spec.name);
            }
            if let Range::DoubleAbove { min, max } = spec.range {
                assert!(d.floating_point_range.is_empty());
                assert!(!verdict(Value::Double(min)) && verdict(Value::Double(min.next_up())) && verdict(Value::Double(max)));
            }
        }
    }

    #[test]
    fn an_empty_list_of_any_type_is_the_empty_array() {
        let c = core();
        let st = c.initial();
        for empty in [
            ParameterValue::ByteArray(vec![]),
            ParameterValue::BooleanArray(vec![]),
            ParameterValue::StringArray(vec![]),
            ParameterValue::IntegerArray(vec![]),
            ParameterValue::DoubleArray(vec![]),
        ] {
            let what = format!("{empty:?}");
            let new = c.apply_ros(&st, &[rp("theta", empty)]).unwrap_or_else(|r| panic!("{what}: {r:?}"));
            assert_eq!(new.set.get("theta"), Some(&Value::DoubleArray(Cow::Owned(vec![]))), "{what}");
        }
        // `ros2 param load` of a dumped 1e-05 sends the string "1e-05": that is the number...
        let small = c.apply_ros(&st, &[rp("friction.coulomb", ParameterValue::String("1e-05".into()))]).unwrap();
        assert_eq!(small.set.f64("friction.coulomb"), 1e-5);
        // ...but a word, a number YAML 1.1 reads as a float anyway ("1.0", "1.5e-3"), or one that
        // is not finite, is still the wrong type.
        for word in ["fast", "inf", "NaN", "", "1.0", "1.5e-3", "1e", "e5", "1e-05x"] {
            let e = c.apply_ros(&st, &[rp("gain", ParameterValue::String(word.into()))]).unwrap_err().reason();
            assert!(e.contains("expected double, got string"), "{word}: {e}");
        }
        // Only empty ones: a list of booleans is still the wrong type, and so is [] for a scalar.
        let e = c.apply_ros(&st, &[rp("theta", ParameterValue::BooleanArray(vec![true]))]).unwrap_err().reason();
        assert!(e.contains("got bool array"), "{e}");
        let e = c.apply_ros(&st, &[rp("gain", ParameterValue::ByteArray(vec![]))]).unwrap_err().reason();
        assert!(e.contains("got byte array"), "{e}");
    }

    #[test]
    fn yaml_1_1_booleans_and_exponents_map_back_to_what_was_dumped() {
        let spec = |choices: &'static [&'static str]| ParamSpec {
            name: "mode",
            default: Value::string("off"),
            range: Range::OneOf(choices),
            unit: "",
            description: "",
            runtime: true,
        };
        // A dumped 'off' comes back from `ros2 param load` as false: the one false-word choice.
        assert_eq!(from_ros(&spec(&["off", "fixed", "adaptive"]), &ParameterValue::Boolean(false)), Ok(Value::string("off")));
        // No true-word among those choices, and two false-words are ambiguous: wrong type.
        assert!(from_ros(&spec(&["off", "fixed", "adaptive"]), &ParameterValue::Boolean(true)).unwrap_err().contains("got bool"));
        assert!(from_ros(&spec(&["off", "no"]), &ParameterValue::Boolean(false)).unwrap_err().contains("got bool"));
        for (text, yes) in [("1e-05", true), ("-2E+20", true), ("1.0", false), ("1e", false), ("e5", false), ("1e-5.0", false)] {
            assert_eq!(is_yaml11_unread_float(text), yes, "{text}");
        }
    }

    #[test]
    fn a_read_only_parameter_set_to_its_own_value_changes_nothing() {
        let c = core();
        let st = c.initial();
        let same = c.apply_ros(&st, &[rp("rate_hz", ParameterValue::Double(1000.0))]).unwrap();
        assert!(c.diff(&st, &same).is_empty());
        let same = c.apply_ros(&st, &[rp("rate_hz", ParameterValue::Integer(1000))]).unwrap();
        assert!(c.diff(&st, &same).is_empty());
        let e = c.apply_ros(&st, &[rp("rate_hz", ParameterValue::Double(999.0))]).unwrap_err().reason();
        assert!(e.contains("cannot be changed while the node runs"), "{e}");
    }

    #[test]
    fn listing_follows_rclcpp() {
        let c = core();
        let all = c.list(&[], 0);
        assert_eq!(all.names, vec!["rate_hz", "gain", "friction.coulomb", "steps", "theta", "use_sim_time"]);
        assert_eq!(all.prefixes, vec!["friction"]);
        assert_eq!(c.list(&[], 1).names.len(), 5);
        assert_eq!(c.list(&["friction".into()], 0).names, vec!["friction.coulomb"]);
    }
}
