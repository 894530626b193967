//! The verbs. Each builds its messages or requests, talks to the nodes through a [`Session`] and
//! prints what `ros2` would print.

use crate::cli::{EchoArgs, EchoTopic, ParamCommand, ReferenceArgs, Waveform, DEFAULT_NODE};
use crate::error::{Error, Result};
use crate::session::Session;
use crate::stats::{loop_stats, LoopStats};
use crate::value::{describe_block, get_line, parse_value};
use feed_msgs::msg::{ControllerState, ReferenceProfile};
use feed_msgs::rcl_interfaces::Log;
use feed_msgs::std_msgs::Float64;
use feed_msgs::topics::{self, Topic};
use feed_msgs::RosMessage;
use futures::StreamExt;
use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces as rcl;
use ros2_client::qos::History;
use ros2_client::{Client, Message, Name, ParameterValue, QosProfile, ServiceMapping, ServiceTypeName};
use serde::Serialize;
use std::collections::BTreeMap;
use std::io::Write;
use std::time::{Duration, Instant};

/// Best-effort, keep-last `depth`: matches reliable and best-effort publishers alike.
fn sampling_qos(depth: usize) -> QosProfile {
    feed_ros::qos::best_effort().history(History::KeepLast { depth })
}

fn out(text: &str) -> Result<()> {
    let mut o = std::io::stdout().lock();
    o.write_all(text.as_bytes())?;
    o.flush()?;
    Ok(())
}

// ---------------------------------------------------------------- reference, setpoint

/// The message for `feedctl reference`, or a usage error naming the option that does not fit.
pub fn reference_message(a: &ReferenceArgs) -> Result<ReferenceProfile> {
    let name = match a.waveform {
        Waveform::Hold => "hold",
        Waveform::Step => "step",
        Waveform::Ramp => "ramp",
        Waveform::Sine => "sine",
    };
    let (needs, allows): (&[&str], &[&str]) = match a.waveform {
        Waveform::Hold => (&[], &["offset"]),
        Waveform::Step => (&["amplitude"], &["amplitude", "offset"]),
        Waveform::Ramp => (&["amplitude", "duration"], &["amplitude", "duration", "offset"]),
        Waveform::Sine => (&["amplitude", "frequency"], &["amplitude", "frequency", "offset", "phase"]),
    };
    let given = [
        ("amplitude", a.amplitude),
        ("frequency", a.frequency),
        ("offset", a.offset),
        ("phase", a.phase),
        ("duration", a.duration),
    ];
    for (opt, v) in given {
        if v.is_some() && !allows.contains(&opt) {
            return Err(Error::Usage(format!("--{opt} does not apply to {name} (it takes: {})", options(allows))));
        }
        if v.is_none() && needs.contains(&opt) {
            return Err(Error::Usage(format!("{name} needs --{opt} (it takes: {})", options(allows))));
        }
    }
    if let Some(f) = a.frequency {
        if f <= 0.0 {
            return Err(Error::Usage(format!("--frequency {f}: must be > 0 Hz")));
        }
    }
    if let Some(d) = a.duration {
        if d <= 0.0 {
            return Err(Error::Usage(format!("--duration {d}: must be > 0 s")));
        }
    }
    Ok(ReferenceProfile {
        header: Default::default(),
        waveform: name.to_string(),
        amplitude: a.amplitude.unwrap_or(0.0),
        frequency: a.frequency.unwrap_or(0.0),
        offset: a.offset.unwrap_or(0.0),
        phase: a.phase.unwrap_or(0.0),
        duration: a.duration.unwrap_or(0.0),
    })
}

fn options(names: &[&str]) -> String {
    if names.is_empty() {
        return "nothing".into();
    }
    names.iter().map(|n| format!("--{n}")).collect::<Vec<_>>().join(", ")
}

pub async fn reference(s: &mut Session, a: &ReferenceArgs) -> Result<()> {
    let msg = reference_message(a)?;
    let topic = s.resolve(topics::REFERENCE_PROFILE.name)?;
    let w = s.writer_on(&topics::REFERENCE_PROFILE)?;
    let text = format!("published {} on {topic}: {}\n", msg.waveform, serde_json::to_string(&msg).unwrap_or_default());
    s.publish_one(&w, &topic, msg).await?;
    out(&text)
}

pub async fn setpoint(s: &mut Session, position: f64) -> Result<()> {
    let topic = s.resolve(topics::SETPOINT.name)?;
    let w = s.writer_on(&topics::SETPOINT)?;
    s.publish_one(&w, &topic, Float64 { data: position }).await?;
    out(&format!("published data: {position} on {topic}\n"))
}

// ---------------------------------------------------------------- param

/// Splits `[NODE] rest...` by count: `positional` words must remain after the optional node.
fn split_node(args: &[String], positional: usize) -> (Option<&str>, &[String]) {
    if args.len() > positional {
        (Some(args[0].as_str()), &args[1..])
    } else {
        (None, args)
    }
}

struct ParamTarget {
    node: String,
}

impl ParamTarget {
    fn new(s: &Session, node: Option<&str>) -> Result<ParamTarget> {
        let node = s
            .resolve(node.unwrap_or(DEFAULT_NODE))
            .map_err(|e| Error::Usage(format!("node name '{}': {e}", node.unwrap_or(DEFAULT_NODE))))?;
        Ok(ParamTarget { node })
    }

    fn client<Req: Message + Clone + 'static, Resp: Message + 'static>(&self, s: &mut Session, service: &str, ty: &str) -> Result<Client<Req, Resp>> {
        let name = Name::new(&self.node, service).map_err(|e| Error::Usage(format!("node name '{}': {e}", self.node)))?;
        let qos = feed_ros::qos::reliable();
        s.node
            .create_client(ServiceMapping::Enhanced, &name, &ServiceTypeName::new("rcl_interfaces", ty), qos.clone(), qos)
            .map_err(Error::dds(&format!("{}/{service} client", self.node)))
    }

    /// Waits for the service, then calls it; re-sends the request every second until the
    /// timeout, in case the server's reply writer had not matched yet when the first went out.
    async fn call<Req: Message + Clone + 'static, Resp: Message + 'static>(&self, s: &Session, c: &Client<Req, Resp>, service: &str, req: Req) -> Result<Resp> {
        let what = format!("node {} to answer {service} (is it running, on this ROS_DOMAIN_ID?)", self.node);
        let timeout = || Error::Timeout { what: what.clone(), timeout: s.timeout };
        let deadline = Instant::now() + s.timeout;
        tokio::time::timeout(s.timeout, c.wait_for_service(&s.node)).await.map_err(|_| timeout())?;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Err(timeout());
            }
            let attempt = left.min(Duration::from_secs(1));
            match tokio::time::timeout(attempt, c.async_call_service(req.clone())).await {
                Ok(Ok(resp)) => return Ok(resp),
                Ok(Err(e)) => return Err(Error::Dds(format!("{}/{service}: {e:?}", self.node))),
                Err(_) => continue,
            }
        }
    }
}

pub async fn param(s: &mut Session, cmd: &ParamCommand) -> Result<()> {
    match cmd {
        ParamCommand::List { node } => {
            let t = ParamTarget::new(s, node.as_deref())?;
            let c = t.client::<rcl::ListParametersRequest, rcl::ListParametersResponse>(s, "list_parameters", "ListParameters")?;
            let resp = t.call(s, &c, "list_parameters", rcl::ListParametersRequest { prefixes: vec![], depth: 0 }).await?;
            let mut names = resp.result.names;
            names.sort();
            out(&names.iter().map(|n| format!("  {n}\n")).collect::<String>())
        }
        ParamCommand::Get { args } => {
            let (node, rest) = split_node(args, 1);
            let t = ParamTarget::new(s, node)?;
            let name = &rest[0];
            let c = t.client::<rcl::GetParametersRequest, rcl::GetParametersResponse>(s, "get_parameters", "GetParameters")?;
            let resp = t.call(s, &c, "get_parameters", rcl::GetParametersRequest { names: vec![name.clone()] }).await?;
            let value = resp.values.into_iter().next().map(ParameterValue::from).unwrap_or(ParameterValue::NotSet);
            match get_line(&value) {
                Some(line) => out(&format!("{line}\n")),
                None => Err(Error::Refused(format!("Parameter not set: {} has no parameter '{name}'", t.node))),
            }
        }
        ParamCommand::Set { args } => {
            let (node, rest) = split_node(args, 2);
            let t = ParamTarget::new(s, node)?;
            let (name, value) = (&rest[0], parse_value(&rest[1]));
            let c = t.client::<rcl::SetParametersRequest, rcl::SetParametersResponse>(s, "set_parameters", "SetParameters")?;
            let req = rcl::SetParametersRequest { parameter: vec![raw::Parameter { name: name.clone(), value: value.into() }] };
            let resp = t.call(s, &c, "set_parameters", req).await?;
            let Some(r) = resp.results.into_iter().next() else {
                return Err(Error::Refused(format!("Setting parameter failed: {} sent no result", t.node)));
            };
            if r.successful {
                let extra = if r.reason.is_empty() { String::new() } else { format!(": {}", r.reason) };
                out(&format!("Set parameter successful{extra}\n"))
            } else if r.reason.is_empty() {
                Err(Error::Refused("Setting parameter failed".into()))
            } else {
                Err(Error::Refused(format!("Setting parameter failed: {}", r.reason)))
            }
        }
        ParamCommand::Describe { args } => {
            let (node, rest) = split_node(args, 1);
            let t = ParamTarget::new(s, node)?;
            let name = &rest[0];
            let c = t.client::<rcl::DescribeParametersRequest, rcl::DescribeParametersResponse>(s, "describe_parameters", "DescribeParameters")?;
            let resp = t.call(s, &c, "describe_parameters", rcl::DescribeParametersRequest { names: vec![name.clone()] }).await?;
            let Some(d) = resp.values.into_iter().next() else {
                return Err(Error::Refused(format!("{} sent no descriptor for '{name}'", t.node)));
            };
            if d.r#type == raw::ParameterType::NOT_SET {
                let why = if d.description.is_empty() { format!("{} has no parameter '{name}'", t.node) } else { d.description };
                return Err(Error::Refused(format!("Parameter not set: {why}")));
            }
            out(&describe_block(&d))
        }
    }
}

// ---------------------------------------------------------------- echo

/// One message as `ros2 topic echo` prints it: a YAML document ended by `---`.
pub fn yaml_document<M: Serialize>(m: &M) -> String {
    let body = serde_yaml_ng::to_string(m).unwrap_or_else(|e| format!("# cannot print: {e}\n"));
    format!("{body}---\n")
}

/// One message as a JSON line (NaN and infinities become null).
pub fn json_line<M: Serialize>(m: &M) -> String {
    let mut s = serde_json::to_string(m).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"));
    s.push('\n');
    s
}

async fn echo_topic<M>(s: &mut Session, topic: &Topic<M>, a: &EchoArgs) -> Result<()>
where
    M: RosMessage + 'static,
{
    let resolved = s.resolve(topic.name)?;
    let sub = s.subscription_on(topic, &sampling_qos(100))?;
    let stream = sub.async_stream();
    futures::pin_mut!(stream);
    let mut n = 0u64;
    while a.count.is_none_or(|c| n < c) {
        let what = if n == 0 {
            format!("a message on {resolved} ({} publisher(s) seen)", s.publisher_count(&resolved))
        } else {
            format!("the next message on {resolved} after {n}")
        };
        let msg = match tokio::time::timeout(s.timeout, stream.next()).await {
            Err(_) => return Err(Error::Timeout { what, timeout: s.timeout }),
            Ok(None) => return Err(Error::Dds(format!("{resolved}: subscription ended"))),
            Ok(Some(Err(e))) => {
                eprintln!("warning: {resolved}: undecodable message skipped: {e}");
                continue;
            }
            Ok(Some(Ok((m, _info)))) => m,
        };
        out(&if a.json { json_line(&msg) } else { yaml_document(&msg) })?;
        n += 1;
    }
    Ok(())
}

pub async fn echo(s: &mut Session, a: &EchoArgs) -> Result<()> {
    match a.topic {
        EchoTopic::State => echo_topic(s, &topics::CONTROLLER_STATE, a).await,
        EchoTopic::JointStates => echo_topic(s, &topics::JOINT_STATES, a).await,
    }
}

// ---------------------------------------------------------------- status

/// Everything `status` found, printable on its own.
pub struct StatusReport {
    pub nodes: Vec<String>,
    pub publishers: Vec<(String, usize)>,
    pub stats: Option<LoopStats>,
    pub window_s: f64,
    /// Distinct (level, logger, text) in order of last appearance, with how often each came.
    pub warnings: Vec<(Log, usize)>,
}

/// Keeps the last `keep` distinct warnings (same level, logger and text counted together).
pub fn summarize_warnings(logs: Vec<Log>, keep: usize) -> Vec<(Log, usize)> {
    let mut out: Vec<(Log, usize)> = Vec::new();
    for l in logs {
        if let Some(i) = out.iter().position(|(o, _)| o.level == l.level && o.name == l.name && o.msg == l.msg) {
            let (_, n) = out.remove(i);
            out.push((l, n + 1));
        } else {
            out.push((l, 1));
        }
    }
    let skip = out.len().saturating_sub(keep);
    out.split_off(skip)
}

fn level_name(l: u8) -> &'static str {
    match l {
        0..=10 => "DEBUG",
        11..=20 => "INFO",
        21..=30 => "WARN",
        31..=40 => "ERROR",
        _ => "FATAL",
    }
}

fn us(x: f64) -> String {
    if x.is_finite() {
        format!("{:.1} us", x * 1e6)
    } else {
        "n/a".into()
    }
}

impl StatusReport {
    pub fn render(&self) -> String {
        let mut o = String::new();
        o += "nodes:\n";
        if self.nodes.is_empty() {
            o += "  (none found)\n";
        }
        for n in &self.nodes {
            o += &format!("  {n}\n");
        }
        o += "publishers:\n";
        for (t, c) in &self.publishers {
            o += &format!("  {t}: {c}\n");
        }
        match &self.stats {
            None => o += &format!("controller: no {} received\n", topics::CONTROLLER_STATE.name),
            Some(st) => {
                o += &format!("controller: {} (mrac.structure {})\n", st.controller, st.mrac_structure);
                let rate = st.loop_rate_hz.map_or("n/a".to_string(), |r| format!("{r:.1} Hz"));
                o += &format!(
                    "loop rate: {rate} (controller_state stamps over {:.1} s; {} messages received, last cycle {})\n",
                    self.window_s, st.messages, st.last_cycle
                );
                o += &format!(
                    "latency: mean {}, max {} (loop_latency); compute max {}\n",
                    us(st.latency_mean_s),
                    us(st.latency_max_s),
                    us(st.compute_max_s)
                );
                o += &format!(
                    "missed cycles: {}; measurement timeouts: {} of {} messages; saturated: {}; not received here: {}\n",
                    st.missed_cycles, st.measurement_timeouts, st.messages, st.saturated, st.not_received
                );
                o += &format!("tracking error: {:.3} mm\n", st.last_tracking_error_m * 1e3);
            }
        }
        o += "warnings (/rosout, level >= WARN, during the window):";
        if self.warnings.is_empty() {
            o += " none\n";
        } else {
            o += "\n";
            for (l, n) in &self.warnings {
                let times = if *n > 1 { format!(" (x{n})") } else { String::new() };
                o += &format!("  [{}] [{:.3}] [{}]: {}{times}\n", level_name(l.level), l.stamp.to_secs_f64(), l.name, l.msg);
            }
        }
        o
    }
}

pub async fn status(s: &mut Session, window: Duration) -> Result<()> {
    let state_topic = s.resolve(topics::CONTROLLER_STATE.name)?;
    let states = s.subscription_on(&topics::CONTROLLER_STATE, &sampling_qos(2000))?;
    let rosout = s.subscription_on(&topics::ROSOUT, &feed_ros::qos::profile(topics::ROSOUT.subscriber_qos))?;
    let mut discovery = s.discovery_reader()?;

    let state_stream = states.async_stream();
    let log_stream = rosout.async_stream();
    futures::pin_mut!(state_stream, log_stream);
    let mut got: Vec<ControllerState> = Vec::new();
    let mut warnings: Vec<Log> = Vec::new();
    let start = Instant::now();
    let first_deadline = tokio::time::Instant::now() + s.timeout;
    let mut window_end: Option<tokio::time::Instant> = None;
    loop {
        let end = window_end.unwrap_or(first_deadline);
        tokio::select! {
            _ = tokio::time::sleep_until(end) => break,
            Some(m) = state_stream.next() => if let Ok((m, _)) = m {
                if window_end.is_none() {
                    window_end = Some(tokio::time::Instant::now() + window);
                }
                got.push(m);
            },
            Some(l) = log_stream.next() => if let Ok((l, _)) = l {
                if l.level >= Log::WARN {
                    warnings.push(l);
                }
            },
        }
    }
    let sampled_s = window_end.map_or(start.elapsed().as_secs_f64(), |_| window.as_secs_f64());

    // Nodes: the latest ros_discovery_info of each participant, hidden nodes (leading '_') left
    // out. A late joiner gets that transient-local sample only after the writer's next
    // heartbeat, so it can lag behind the data: if no node is known yet, wait up to --timeout
    // more for one.
    let mut by_participant: BTreeMap<String, Vec<String>> = BTreeMap::new();
    let mut drain = |by: &mut BTreeMap<String, Vec<String>>| loop {
        match discovery.take_next_sample() {
            Ok(Some(sample)) => {
                let info = sample.into_value();
                let names = info
                    .nodes()
                    .iter()
                    .filter(|n| !n.name().starts_with('_'))
                    .map(|n| n.fully_qualified_name())
                    .collect();
                by.insert(format!("{:?}", info.gid()), names);
            }
            Ok(None) => break,
            Err(_) => continue, // an undecodable sample: skip it
        }
    };
    let nodes_deadline = Instant::now() + s.timeout;
    loop {
        drain(&mut by_participant);
        if by_participant.values().any(|v| !v.is_empty())
            || !s.nodes_with_parameter_services().is_empty()
            || Instant::now() >= nodes_deadline
        {
            break;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let mut nodes: Vec<String> = by_participant.into_values().flatten().collect();
    nodes.extend(s.nodes_with_parameter_services());
    nodes.sort();
    nodes.dedup();

    let mut publishers = Vec::new();
    for t in [topics::CONTROLLER_STATE.name, topics::JOINT_STATES.name, topics::COMMAND.name] {
        let r = s.resolve(t)?;
        let c = s.publisher_count(&r);
        publishers.push((r, c));
    }
    let report = StatusReport { nodes, publishers, stats: loop_stats(&got), window_s: sampled_s, warnings: summarize_warnings(warnings, 10) };
    out(&report.render())?;
    if report.stats.is_none() {
        return Err(Error::Timeout { what: format!("a message on {state_topic}"), timeout: s.timeout });
    }
    Ok(())
}
