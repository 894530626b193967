//! The test's own ROS 2 node on ros2-client: recorders, publishers, parameter client.
//!
//! Everything here must run inside a tokio runtime (the spinner and recorders are tasks).

use feed_msgs::RosMessage;
use futures::StreamExt;
use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces as rcl;
use ros2_client::{
    Client, Context, ContextOptions, MessageTypeName, Name, Node, NodeName, NodeOptions, ParameterValue, Publisher, QosProfile,
    ServiceMapping, ServiceTypeName, Subscription,
};
use serde::{de::DeserializeOwned, Serialize};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::sync::Notify;

/// Time allowed for discovery and for each service answer.
pub const DISCOVERY_TIMEOUT: Duration = Duration::from_secs(30);

/// ros2-client's type name of a feed_msgs type (`pkg/msg/Type` → `pkg`, `Type`).
pub fn type_name<M: RosMessage>() -> MessageTypeName {
    let t = feed_msgs::split_type_name(M::TYPE_NAME).unwrap_or_else(|e| panic!("{}: {e}", M::TYPE_NAME));
    MessageTypeName::new(&t.package, &t.name)
}

/// A ROS 2 node of the test, on its own domain.
pub struct Peer {
    pub node: Node,
    _spinner: tokio::task::JoinHandle<()>,
    _context: Context,
}

impl Peer {
    pub fn new(domain: u16, name: &str) -> Peer {
        let context = Context::with_options(ContextOptions::new().domain_id(domain)).expect("DDS context");
        let mut node = context
            .new_node(NodeName::new("/", name).expect("node name"), NodeOptions::new().enable_rosout(false))
            .expect("node");
        let spinner = node.spinner().expect("spinner");
        let spinner = tokio::spawn(async move {
            let _ = spinner.spin().await;
        });
        Peer { node, _spinner: spinner, _context: context }
    }

    fn topic<M: RosMessage>(&mut self, topic: &str, qos: &QosProfile) -> ros2_client::dds::rustdds::Topic {
        let name = Name::parse(topic).unwrap_or_else(|e| panic!("topic {topic}: {e:?}"));
        self.node.create_topic(&name, type_name::<M>(), qos).unwrap_or_else(|e| panic!("topic {topic}: {e}"))
    }

    /// A subscription on the absolute `topic`.
    pub fn subscription<M: RosMessage + 'static>(&mut self, topic: &str, qos: &QosProfile) -> Subscription<M> {
        let t = self.topic::<M>(topic, qos);
        self.node.create_subscription(&t, Some(qos.clone())).unwrap_or_else(|e| panic!("subscription {topic}: {e}"))
    }

    /// A publisher on the absolute `topic`.
    pub fn publisher<M: RosMessage>(&mut self, topic: &str, qos: &QosProfile) -> Publisher<M> {
        let t = self.topic::<M>(topic, qos);
        self.node.create_publisher(&t, Some(qos.clone())).unwrap_or_else(|e| panic!("publisher {topic}: {e}"))
    }

    /// Waits until `sub` has `n` matched publishers.
    pub async fn wait_for_publishers<M: 'static>(&self, sub: &Subscription<M>, n: usize, timeout: Duration) -> Result<(), String> {
        wait_count(timeout, || sub.get_publisher_count(&self.node), n).await.map_err(|have| {
            format!("subscription {:?}: {have} of {n} publishers matched within {timeout:?}", sub.guid())
        })
    }

    /// Waits until `publisher` has `n` matched subscriptions.
    pub async fn wait_for_subscribers<M: Serialize>(&self, publisher: &Publisher<M>, n: usize, timeout: Duration) -> Result<(), String> {
        wait_count(timeout, || publisher.get_subscription_count(&self.node), n).await.map_err(|have| {
            format!("publisher {:?}: {have} of {n} subscriptions matched within {timeout:?}", publisher.guid())
        })
    }

    /// Records every message of `topic` (matched first: waits for `publishers` publishers).
    pub async fn record<M>(&mut self, topic: &str, qos: &QosProfile, publishers: usize) -> Result<Recorder<M>, String>
    where
        M: RosMessage + Clone + Send + Sync + 'static,
    {
        let sub = self.subscription::<M>(topic, qos);
        if publishers > 0 {
            self.wait_for_publishers(&sub, publishers, DISCOVERY_TIMEOUT).await.map_err(|e| format!("{topic}: {e}"))?;
        }
        Ok(Recorder::spawn(sub))
    }

    /// Records `topic` without waiting for any publisher.
    pub fn record_now<M: RosMessage + Clone + Send + Sync + 'static>(&mut self, topic: &str, qos: &QosProfile) -> Recorder<M> {
        Recorder::spawn(self.subscription::<M>(topic, qos))
    }

    /// A client of `target`'s parameter services (fully qualified node name, e.g. `/feed_controller`).
    pub fn param_client(&mut self, target: &str) -> ParamClient {
        let qos = feed_ros::qos::reliable();
        macro_rules! client {
            ($svc:literal, $ty:literal) => {
                self.node
                    .create_client(
                        ServiceMapping::Enhanced,
                        &Name::new(target, $svc).expect("service name"),
                        &ServiceTypeName::new("rcl_interfaces", $ty),
                        qos.clone(),
                        qos.clone(),
                    )
                    .expect("service client")
            };
        }
        ParamClient {
            target: target.to_string(),
            get: client!("get_parameters", "GetParameters"),
            set: client!("set_parameters", "SetParameters"),
        }
    }
}

async fn wait_count(timeout: Duration, count: impl Fn() -> usize, wanted: usize) -> Result<(), usize> {
    let deadline = Instant::now() + timeout;
    loop {
        let have = count();
        if have >= wanted {
            return Ok(());
        }
        if Instant::now() >= deadline {
            return Err(have);
        }
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
}

/// Every message received on one subscription, with its local receive time.
pub struct Recorder<M> {
    shared: Arc<(Mutex<Vec<(M, Instant)>>, Notify)>,
    task: tokio::task::JoinHandle<()>,
}

impl<M> Drop for Recorder<M> {
    fn drop(&mut self) {
        self.task.abort();
    }
}

impl<M: DeserializeOwned + Clone + Send + Sync + 'static> Recorder<M> {
    fn spawn(sub: Subscription<M>) -> Recorder<M> {
        let shared = Arc::new((Mutex::new(Vec::new()), Notify::new()));
        let inner = Arc::clone(&shared);
        let task = tokio::spawn(async move {
            let stream = sub.async_stream();
            futures::pin_mut!(stream);
            while let Some(item) = stream.next().await {
                if let Ok((m, _info)) = item {
                    inner.0.lock().unwrap().push((m, Instant::now()));
                    inner.1.notify_waiters();
                }
            }
        });
        Recorder { shared, task }
    }

    pub fn len(&self) -> usize {
        self.shared.0.lock().unwrap().len()
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// A copy of everything received so far.
    pub fn messages(&self) -> Vec<M> {
        self.shared.0.lock().unwrap().iter().map(|(m, _)| m.clone()).collect()
    }
    /// A copy with receive times.
    pub fn timed(&self) -> Vec<(M, Instant)> {
        self.shared.0.lock().unwrap().clone()
    }
    pub fn last(&self) -> Option<M> {
        self.shared.0.lock().unwrap().last().map(|(m, _)| m.clone())
    }

    /// Waits until `done(all messages so far)` holds, or `timeout` passes.
    pub async fn wait_until(&self, what: &str, timeout: Duration, done: impl Fn(&[(M, Instant)]) -> bool) -> Result<(), String> {
        let deadline = Instant::now() + timeout;
        loop {
            let notified = self.shared.1.notified();
            tokio::pin!(notified);
            notified.as_mut().enable();
            {
                let v = self.shared.0.lock().unwrap();
                if done(&v) {
                    return Ok(());
                }
                if Instant::now() >= deadline {
                    return Err(format!("timed out after {timeout:?} waiting for {what} ({} messages received)", v.len()));
                }
            }
            let left = deadline.saturating_duration_since(Instant::now());
            let _ = tokio::time::timeout(left.min(Duration::from_millis(100)), notified).await;
        }
    }

    /// Waits for `n` messages in all.
    pub async fn wait_for(&self, n: usize, timeout: Duration) -> Result<(), String> {
        self.wait_until(&format!("{n} messages"), timeout, |v| v.len() >= n).await
    }
}

/// A client of one node's get/set parameter services.
pub struct ParamClient {
    target: String,
    get: Client<rcl::GetParametersRequest, rcl::GetParametersResponse>,
    set: Client<rcl::SetParametersRequest, rcl::SetParametersResponse>,
}

/// The answer to one set request.
#[derive(Debug, Clone)]
pub struct SetResult {
    pub successful: bool,
    pub reason: String,
}

impl ParamClient {
    pub async fn wait_for_services(&self, node: &Node) -> Result<(), String> {
        let both = async {
            self.get.wait_for_service(node).await;
            self.set.wait_for_service(node).await;
        };
        tokio::time::timeout(DISCOVERY_TIMEOUT, both)
            .await
            .map_err(|_| format!("parameter services of {} not found within {DISCOVERY_TIMEOUT:?}", self.target))
    }

    pub async fn get(&self, name: &str) -> ParameterValue {
        let req = rcl::GetParametersRequest { names: vec![name.into()] };
        let r = tokio::time::timeout(DISCOVERY_TIMEOUT, self.get.async_call_service(req))
            .await
            .unwrap_or_else(|_| panic!("get {name} on {}: no answer", self.target))
            .unwrap_or_else(|e| panic!("get {name} on {}: {e:?}", self.target));
        r.values.into_iter().next().map(Into::into).unwrap_or(ParameterValue::NotSet)
    }

    pub async fn set(&self, name: &str, value: ParameterValue) -> SetResult {
        let req = rcl::SetParametersRequest { parameter: vec![raw::Parameter { name: name.into(), value: value.into() }] };
        let mut r = tokio::time::timeout(DISCOVERY_TIMEOUT, self.set.async_call_service(req))
            .await
            .unwrap_or_else(|_| panic!("set {name} on {}: no answer", self.target))
            .unwrap_or_else(|e| panic!("set {name} on {}: {e:?}", self.target));
        assert_eq!(r.results.len(), 1, "set {name}: one result per parameter expected");
        let res = r.results.remove(0);
        SetResult { successful: res.successful, reason: res.reason }
    }
}
