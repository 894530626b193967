//! `NodeShell`: start-up of a feed node from its parameter table and command line.

use crate::clock::NodeClock;
use feed_msgs::rosgraph_msgs::Clock;
use crate::discovery::DiscoveryRange;
use crate::error::{NameError, ShellError, StartError};
use crate::logging::{forward_library_logs, install_library_logger, LogLevels, Logger};
use crate::names::{NodeIdentity, Remap};
use crate::params::{CommitGate, ParamCore, ParamServers, ParamTask, Validator};
use crate::scheduling;
use feed_msgs::topics::CLOCK;
use feed_params::scheduling::{CPU_AFFINITY, THREAD_PRIORITY};
use feed_params::{load_params_file_for, parse_ros_args, ParamSet, ParamTable, Value};
use futures::StreamExt;
use ros2_client::{
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher, QosProfile, ServiceMapping,
    ServiceTypeName, Subscription,
};
use serde::{de::DeserializeOwned, Serialize};
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::sync::watch;
use tokio::task::JoinHandle;

/// Reads ROS_DOMAIN_ID (unset or empty: 0). ros2-client's `Context::new` ignores it.
pub fn domain_id_from_env() -> Result<u16, StartError> {
    match std::env::var("ROS_DOMAIN_ID") {
        Err(_) => Ok(0),
        Ok(s) if s.trim().is_empty() => Ok(0),
        Ok(s) => match s.trim().parse::<u16>() {
            Ok(d) if d <= 101 || (215..=232).contains(&d) => Ok(d),
            _ => Err(StartError::DomainId(s)),
        },
    }
}

/// A running node: the ros2-client node with its spinner, the parameter services, the /clock
/// subscription and the logger. Dropping it stops its background tasks.
pub struct NodeShell {
    tasks: Vec<JoinHandle<()>>,
    /// Ends by itself when the node is dropped (which signals it).
    spinner: Option<JoinHandle<()>>,
    /// `None` only inside [`NodeShell::shutdown`].
    node: Option<Node>,
    identity: NodeIdentity,
    domain_id: u16,
    discovery: DiscoveryRange,
    params: watch::Receiver<ParamSet>,
    commit_gate: CommitGate,
    clock: NodeClock,
    logger: Logger,
    rest: Vec<String>,
    /// Declared last, so dropped last: the node's writers go while the participant still
    /// exists (ros2-client's `Node` drops its context before its own writers).
    _context: Context,
}

impl Drop for NodeShell {
    fn drop(&mut self) {
        for t in self.tasks.iter().chain(&self.spinner) {
            t.abort();
        }
    }
}

fn dds<E: std::fmt::Display>(what: &'static str) -> impl Fn(E) -> StartError {
    move |e| StartError::Dds(format!("{what}: {e}"))
}

impl NodeShell {
    /// Starts a node from its parameter table and command line.
    ///
    /// `argv` is the command line as `std::env::args()` gives it (program name first). The
    /// `--ros-args` part is parsed (`-p`, `--params-file`, `-r` including `__node`/`__ns`,
    /// `--log-level`); everything else is left in [`NodeShell::rest_args`]. The node name is
    /// `table.node` unless remapped. Params files are applied in order, then `-p`; each value is
    /// checked against the table, then the whole set against `validate` (the node's config
    /// builder). Any error is returned before anything is created ([`StartError::exit_code`] 2).
    ///
    /// Then it applies `cpu_affinity` / `thread_priority` if the table has them, joins ROS_DOMAIN_ID in
    /// the ROS_AUTOMATIC_DISCOVERY_RANGE, creates the node, spawns its spinner and serves the six
    /// parameter services from the table: a set from outside is type/range-checked
    /// (`ParamSet::set_at_runtime`, read-only rows refuse), then the whole candidate set goes to
    /// `validate`; an error is answered `successful=false` with the reason and changes nothing,
    /// success delivers the new set on [`NodeShell::param_updates`], publishes
    /// /parameter_events and logs the change. `use_sim_time` is added if the table lacks it.
    ///
    /// Must be called inside a tokio runtime (it spawns tasks).
    pub fn start<V>(table: &'static ParamTable, argv: impl IntoIterator<Item = String>, validate: V) -> Result<NodeShell, StartError>
    where
        V: Fn(&ParamSet) -> Result<(), String> + Send + Sync + 'static,
    {
        let runtime = tokio::runtime::Handle::try_current().map_err(|_| StartError::NoRuntime)?;
        let args = parse_ros_args(argv.into_iter().skip(1))?;
        let levels = LogLevels::parse(&args.log_levels).map_err(StartError::LogLevel)?;
        let remaps = args
            .remaps
            .iter()
            .map(|r| Remap { node: r.node.clone(), from: r.from.clone(), to: r.to.clone() })
            .collect();
        let name = args.node_name.clone().unwrap_or_else(|| table.node.to_string());
        let identity = NodeIdentity::new(&name, args.namespace.as_deref().unwrap_or("/"), remaps)?;

        // Parameters: files in order, then -p, then the whole set through the config builder.
        let core = Arc::new(ParamCore::new(table, Box::new(validate) as Box<Validator>));
        let mut changes: Vec<(String, Value)> = Vec::new();
        for file in &args.params_files {
            let known = |name: &str| name == "use_sim_time" || table.spec(name).is_some();
            let from_file = load_params_file_for(file, identity.name(), identity.namespace(), known)
                .map_err(StartError::Params)?;
            changes.extend(from_file);
        }
        changes.extend(args.params.iter().cloned());
        let state = core.apply(&core.initial(), &changes, false).map_err(|r| match r {
            crate::params::Refusal::Param(s) => StartError::Params(s),
            crate::params::Refusal::Invalid(s) => StartError::Invalid(s),
        })?;
        let domain_id = domain_id_from_env()?;
        let discovery = DiscoveryRange::from_env()?;
        // Before the participant exists, so the DDS threads it starts inherit it.
        let scheduling = Self::apply_scheduling(&state.set)?;

        install_library_logger(&levels, &identity.logger_name());
        let context = Context::from_domain_participant(discovery.participant(domain_id)?).map_err(dds("context"))?;
        let node_name = NodeName::new(identity.namespace(), identity.name())
            .map_err(|e| StartError::Name(NameError(format!("node name: {e}"))))?;
        let options = NodeOptions::new().enable_rosout(true).start_parameter_services(false);
        let mut node = context.new_node(node_name, options).map_err(dds("node"))?;
        let spinner = node.spinner().map_err(dds("spinner"))?;
        let clock = NodeClock::new(state.use_sim_time);
        let logger_name = identity.logger_name();
        let threshold = levels.level(&logger_name);
        let logger = Logger::new(node.logging_handle(), logger_name, clock.clone(), threshold);
        let mut tasks = vec![forward_library_logs(&logger, &runtime)];
        let spin_logger = logger.clone();
        let spinner = Some(runtime.spawn(async move {
            if let Err(e) = spinner.spin().await {
                spin_logger.error(&format!("spinner stopped: {e}"));
            }
        }));

        // /clock as rosgraph_msgs/Clock (ros2-client's own sim time uses the wrong type).
        let (clock_package, clock_type) = CLOCK.package_and_type();
        let clock_topic = node
            .create_topic(&Name::parse(CLOCK.name).expect("valid"), MessageTypeName::new(clock_package, clock_type), &crate::qos::clock())
            .map_err(dds("/clock topic"))?;
        let clock_sub: Subscription<Clock> =
            node.create_subscription(&clock_topic, Some(crate::qos::clock())).map_err(dds("/clock subscription"))?;
        let sim_clock = clock.clone();
        tasks.push(runtime.spawn(async move {
            let stream = clock_sub.async_stream();
            futures::pin_mut!(stream);
            while let Some(msg) = stream.next().await {
                if let Ok((c, _)) = msg {
                    sim_clock.update_sim_time(c.clock);
                }
            }
        }));

        let servers = Self::param_servers(&mut node, &identity, &context)?;
        let (tx, rx) = watch::channel(state.set.clone());
        let commit_gate = CommitGate::default();
        let task = ParamTask {
            core: Arc::clone(&core),
            state,
            tx,
            clock: clock.clone(),
            logger: logger.clone(),
            node_fq_name: identity.fully_qualified_name(),
            matched: node.matched_readers(),
            commit_gate: Arc::clone(&commit_gate),
        };
        task.announce(&servers);
        tasks.push(runtime.spawn(task.run(servers)));

        let shell = NodeShell {
            tasks,
            spinner,
            node: Some(node),
            identity,
            domain_id,
            discovery,
            params: rx,
            commit_gate,
            clock,
            logger,
            rest: args.rest,
            _context: context,
        };
        shell.log_startup(&scheduling);
        Ok(shell)
    }

    /// Leaves the ROS graph, announced: stops the shell's tasks and waits until they are gone
    /// (the spinner holds the ros2-client context, which holds the participant), then drops the
    /// node, whose context broadcasts ros_discovery_info without it, and then the participant,
    /// which disposes its endpoints and itself to every peer before its threads stop. When this
    /// returns the peers have been told; a process may exit right after. Dropping the shell
    /// instead only aborts the tasks, and a process that exits before the runtime gets to drop
    /// them leaves its node in other participants' graph until its lease runs out.
    ///
    /// The node's own publishers and subscriptions hold the participant only weakly: they may
    /// outlive this (they are dead then).
    pub async fn shutdown(mut self) {
        for task in std::mem::take(&mut self.tasks) {
            task.abort();
            let _ = task.await;
        }
        drop(self.node.take());
        if let Some(spinner) = self.spinner.take() {
            let abort = spinner.abort_handle();
            if tokio::time::timeout(Duration::from_secs(1), spinner).await.is_err() {
                abort.abort();
            }
        }
        // The node's context is the last owner of the participant: dropping it joins RustDDS's
        // discovery and event-loop threads after they sent the disposals.
        drop(self);
    }

    fn param_servers(node: &mut Node, id: &NodeIdentity, ctx: &Context) -> Result<ParamServers, StartError> {
        let fq = id.fully_qualified_name();
        let qos = crate::qos::reliable();
        macro_rules! server {
            ($svc:literal, $ty:literal) => {
                node.create_server(
                    ServiceMapping::Enhanced,
                    &Name::new(&fq, $svc).map_err(|e| StartError::Name(NameError(format!("{fq}/{}: {e}", $svc))))?,
                    &ServiceTypeName::new("rcl_interfaces", $ty),
                    qos.clone(),
                    qos.clone(),
                )
                .map_err(dds($svc))?
            };
        }
        Ok(ParamServers {
            get: server!("get_parameters", "GetParameters"),
            get_types: server!("get_parameter_types", "GetParameterTypes"),
            set: server!("set_parameters", "SetParameters"),
            set_atomically: server!("set_parameters_atomically", "SetParametersAtomically"),
            list: server!("list_parameters", "ListParameters"),
            describe: server!("describe_parameters", "DescribeParameters"),
            events: node
                .create_publisher(&ctx.get_parameter_events_topic(), None)
                .map_err(dds("/parameter_events"))?,
        })
    }

    /// `cpu_affinity` / `thread_priority`, when the node's table has them.
    fn apply_scheduling(set: &ParamSet) -> Result<Option<scheduling::Applied>, StartError> {
        let integer = |name: &str| match set.get(name) {
            Some(Value::Integer(i)) => Some(*i),
            _ => None,
        };
        let cpu = integer(CPU_AFFINITY.name).filter(|&c| c >= 0).map(|c| c as usize);
        let priority = integer(THREAD_PRIORITY.name).filter(|&p| p > 0).map(|p| p as i32);
        if cpu.is_none() && priority.is_none() {
            return Ok(None);
        }
        scheduling::apply(cpu, priority).map(Some).map_err(StartError::Scheduling)
    }

    fn log_startup(&self, scheduling: &Option<scheduling::Applied>) {
        let p = self.params();
        let values: Vec<String> = p.iter().map(|(spec, v)| format!("{}={v}", spec.name)).collect();
        self.logger.info(&format!(
            "{} started on ROS_DOMAIN_ID {} (discovery range {}{}, use_sim_time={}); parameters: {}",
            self.identity.fully_qualified_name(),
            self.domain_id,
            self.discovery.name(),
            match crate::discovery::static_peers_from_env() {
                Ok(peers) if !peers.is_empty() => {
                    format!(", static peers {}", peers.iter().map(|p| p.to_string()).collect::<Vec<_>>().join(";"))
                }
                _ => String::new(),
            },
            self.clock.use_sim_time(),
            values.join(", ")
        ));
        if let Some(a) = scheduling {
            let cpu = a.cpu.map_or("not pinned".to_string(), |c| format!("pinned to CPU {c}"));
            let policy = a.fifo_priority.map_or("normal scheduling".to_string(), |p| format!("SCHED_FIFO {p}"));
            self.logger.info(&format!("{} threads {cpu}, {policy}; threads started later inherit both", a.threads));
            if let Some(reason) = &a.priority_refused {
                self.logger.warn(&format!("thread_priority {}: SCHED_FIFO refused ({reason}): running under the normal scheduler", p.i64(THREAD_PRIORITY.name)));
            }
        }
    }

    /// The current parameter values (validated).
    pub fn params(&self) -> ParamSet {
        self.params.borrow().clone()
    }
    /// A receiver that sees every accepted run-time change (`changed()` then `borrow_and_update()`).
    pub fn param_updates(&self) -> watch::Receiver<ParamSet> {
        self.params.clone()
    }
    /// The lock the parameter service holds from validating a request to delivering its set to
    /// [`NodeShell::param_updates`] ([`CommitGate`]).
    pub fn param_commit_gate(&self) -> CommitGate {
        Arc::clone(&self.commit_gate)
    }
    pub fn identity(&self) -> &NodeIdentity {
        &self.identity
    }
    pub fn domain_id(&self) -> u16 {
        self.domain_id
    }
    pub fn discovery_range(&self) -> DiscoveryRange {
        self.discovery
    }
    pub fn clock(&self) -> NodeClock {
        self.clock.clone()
    }
    pub fn logger(&self) -> Logger {
        self.logger.clone()
    }
    /// The program's own arguments (outside `--ros-args`), program name excluded.
    pub fn rest_args(&self) -> &[String] {
        &self.rest
    }
    /// The ros2-client node, for anything the shell does not wrap.
    pub fn node(&self) -> &Node {
        self.node.as_ref().expect("the node lives until shutdown")
    }
    pub fn node_mut(&mut self) -> &mut Node {
        self.node.as_mut().expect("the node lives until shutdown")
    }

    /// Resolves a topic name (namespace, `~`, remaps) to its fully qualified form.
    pub fn resolve(&self, topic: &str) -> Result<String, NameError> {
        self.identity.resolve(topic)
    }

    /// A publisher on `topic` (resolved as [`NodeShell::resolve`]) of type `package/msg/Type`.
    /// Use [`crate::qos::reliable`] unless you know the subscribers are best-effort.
    pub fn publisher<M: Serialize>(&mut self, topic: &str, package: &str, ty: &str, qos: &QosProfile) -> Result<Publisher<M>, ShellError> {
        let name = self.identity.resolve_name(topic)?;
        let err = |reason: String| ShellError::Create { what: "publisher", topic: name.to_string(), reason };
        let t = self.node_mut().create_topic(&name, MessageTypeName::new(package, ty), qos).map_err(|e| err(e.to_string()))?;
        self.node_mut().create_publisher(&t, Some(qos.clone())).map_err(|e| err(e.to_string()))
    }

    /// A subscription on `topic` of type `package/msg/Type`.
    pub fn subscription<M: DeserializeOwned + 'static>(&mut self, topic: &str, package: &str, ty: &str, qos: &QosProfile) -> Result<Subscription<M>, ShellError> {
        let name = self.identity.resolve_name(topic)?;
        let err = |reason: String| ShellError::Create { what: "subscription", topic: name.to_string(), reason };
        let t = self.node_mut().create_topic(&name, MessageTypeName::new(package, ty), qos).map_err(|e| err(e.to_string()))?;
        self.node_mut().create_subscription(&t, Some(qos.clone())).map_err(|e| err(e.to_string()))
    }

    /// The /clock publisher a lockstep simulator uses: reliable keep-last 1, which matches both
    /// rclpy's best-effort time source and reliable subscribers.
    pub fn clock_publisher(&mut self) -> Result<Publisher<Clock>, ShellError> {
        let (package, ty) = CLOCK.package_and_type();
        self.publisher(CLOCK.name, package, ty, &crate::qos::profile(CLOCK.publisher_qos))
    }

    async fn wait_count(&self, what: &'static str, topic: String, wanted: usize, timeout: Duration, count: impl Fn() -> usize) -> Result<(), ShellError> {
        let deadline = Instant::now() + timeout;
        let events = self.node().status_receiver();
        loop {
            let have = count();
            if have >= wanted {
                return Ok(());
            }
            let now = Instant::now();
            if now >= deadline {
                return Err(ShellError::Timeout { what, topic, wanted, have, timeout });
            }
            // Wake on a graph event, or re-check every 20 ms (events can be dropped when the
            // crate's bounded event channel is full).
            let step = (deadline - now).min(Duration::from_millis(20));
            match &events {
                Some(rx) => {
                    let _ = tokio::time::timeout(step, rx.recv()).await;
                }
                None => tokio::time::sleep(step).await,
            }
        }
    }

    /// Waits until `publisher` has at least `n` matched subscriptions, or `timeout` passes.
    pub async fn wait_for_subscribers<M: Serialize>(&self, publisher: &Publisher<M>, n: usize, timeout: Duration) -> Result<(), ShellError> {
        let topic = format!("publisher {:?}", publisher.guid());
        self.wait_count("subscriptions", topic, n, timeout, || publisher.get_subscription_count(self.node())).await
    }

    /// Waits until `subscription` has at least `n` matched publishers, or `timeout` passes.
    pub async fn wait_for_publishers<M: 'static>(&self, subscription: &Subscription<M>, n: usize, timeout: Duration) -> Result<(), ShellError> {
        let topic = format!("subscription {:?}", subscription.guid());
        self.wait_count("publishers", topic, n, timeout, || subscription.get_publisher_count(self.node())).await
    }
}
