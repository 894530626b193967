//! One short-lived ros2-client node for a feedctl command: joins ROS_DOMAIN_ID, spins in the
//! background, resolves names against `--namespace`, and waits for peers with the timeout.

use crate::error::{Error, Result};
use feed_msgs::topics::Topic;
use feed_msgs::RosMessage;
use feed_ros::NodeIdentity;
use ros2_client::entities_info::ParticipantEntitiesInfo;
use ros2_client::{Context, MessageTypeName, Node, NodeName, NodeOptions, QosProfile, Subscription};
use rustdds::no_key::DataWriter;
use rustdds::{CDRSerializerAdapter, QosPolicies};
use serde::{de::DeserializeOwned, Serialize};
use std::time::{Duration, Instant};
use tokio::task::JoinHandle;

/// How often a wait re-checks its condition.
const POLL: Duration = Duration::from_millis(20);

pub struct Session {
    pub node: Node,
    ctx: Context,
    identity: NodeIdentity,
    pub timeout: Duration,
    spin: JoinHandle<()>,
}

impl Drop for Session {
    fn drop(&mut self) {
        self.spin.abort();
    }
}

/// A writer straight on RustDDS, so a command can wait until its one message is acknowledged
/// before the process exits (ros2-client's Publisher does not offer that).
pub type Writer<M> = DataWriter<M, CDRSerializerAdapter<M>>;

impl Session {
    /// Must run inside a tokio runtime.
    pub fn open(namespace: &str, timeout: Duration) -> Result<Session> {
        let domain = feed_ros::domain_id_from_env().map_err(|e| Error::Usage(e.to_string()))?;
        let identity = NodeIdentity::new(&format!("_feedctl_{}", std::process::id()), namespace, vec![])
            .map_err(|e| Error::Usage(format!("--namespace '{namespace}': {e}")))?;
        // ROS_AUTOMATIC_DISCOVERY_RANGE as the nodes read it, so `LOCALHOST` keeps feedctl on loopback too.
        let range = feed_ros::DiscoveryRange::from_env().map_err(|e| Error::Usage(e.to_string()))?;
        let participant = range.participant(domain).map_err(|e| Error::Dds(e.to_string()))?;
        let ctx = Context::from_domain_participant(participant).map_err(Error::dds("context"))?;
        let name = NodeName::new(identity.namespace(), identity.name()).map_err(Error::dds("node name"))?;
        let options = NodeOptions::new().enable_rosout(false).start_parameter_services(false);
        let mut node = ctx.new_node(name, options).map_err(Error::dds("node"))?;
        let spinner = node.spinner().map_err(Error::dds("spinner"))?;
        let spin = tokio::spawn(async move {
            let _ = spinner.spin().await;
        });
        Ok(Session { node, ctx, identity, timeout, spin })
    }

    /// `feed/x` → `/<ns>/feed/x`; absolute names stay.
    pub fn resolve(&self, name: &str) -> Result<String> {
        Ok(self.identity.resolve(name)?)
    }

    fn topic(&mut self, name: &str, package: &str, ty: &str, qos: &QosProfile) -> Result<rustdds::Topic> {
        let resolved = self.identity.resolve_name(name)?;
        self.node
            .create_topic(&resolved, MessageTypeName::new(package, ty), qos)
            .map_err(Error::dds(&format!("topic {name}")))
    }

    pub fn writer<M: Serialize>(&mut self, name: &str, package: &str, ty: &str, qos: &QosProfile) -> Result<Writer<M>> {
        let topic = self.topic(name, package, ty, qos)?;
        let policies: QosPolicies = qos.into();
        let dp = self.ctx.domain_participant();
        let publisher = dp.create_publisher(&policies).map_err(Error::dds("publisher"))?;
        publisher.create_datawriter_no_key_cdr::<M>(&topic, Some(policies)).map_err(Error::dds("writer"))
    }

    /// A writer on one of the interface's topics, with the QoS its publisher offers.
    pub fn writer_on<M: RosMessage>(&mut self, topic: &Topic<M>) -> Result<Writer<M>> {
        let (package, ty) = topic.package_and_type();
        self.writer(topic.name, package, ty, &feed_ros::qos::profile(topic.publisher_qos))
    }

    /// A subscription on one of the interface's topics, with a QoS of feedctl's choosing.
    pub fn subscription_on<M: RosMessage + 'static>(&mut self, topic: &Topic<M>, qos: &QosProfile) -> Result<Subscription<M>> {
        let (package, ty) = topic.package_and_type();
        self.subscription(topic.name, package, ty, qos)
    }

    pub fn subscription<M: DeserializeOwned + 'static>(&mut self, name: &str, package: &str, ty: &str, qos: &QosProfile) -> Result<Subscription<M>> {
        let topic = self.topic(name, package, ty, qos)?;
        self.node.create_subscription(&topic, Some(qos.clone())).map_err(Error::dds(&format!("subscription {name}")))
    }

    /// Polls `ready` until it holds or the timeout passes; `what` names the awaited peer.
    pub async fn wait_until(&self, what: &str, mut ready: impl FnMut() -> bool) -> Result<()> {
        let deadline = Instant::now() + self.timeout;
        while !ready() {
            let now = Instant::now();
            if now >= deadline {
                return Err(Error::Timeout { what: what.to_string(), timeout: self.timeout });
            }
            tokio::time::sleep(POLL.min(deadline - now)).await;
        }
        Ok(())
    }

    /// Publishes one message once a subscriber matched, then waits until every matched reliable
    /// subscriber acknowledged it.
    pub async fn publish_one<M: Serialize>(&self, writer: &Writer<M>, topic: &str, msg: M) -> Result<()> {
        use rustdds::{DataWriterStatus, StatusEvented};
        let mut matched = 0;
        self.wait_until(&format!("a subscriber on {topic}"), || {
            while let Some(st) = writer.try_recv_status() {
                if let DataWriterStatus::PublicationMatched { current, .. } = st {
                    matched = current.count();
                }
            }
            matched > 0
        })
        .await?;
        writer.write(msg, None).map_err(Error::dds(&format!("publish on {topic}")))?;
        match tokio::time::timeout(self.timeout, writer.async_wait_for_acknowledgments()).await {
            Ok(Ok(true)) => Ok(()),
            Ok(Ok(false)) | Err(_) => Err(Error::Timeout {
                what: format!("the subscribers on {topic} to acknowledge the message"),
                timeout: self.timeout,
            }),
            Ok(Err(e)) => Err(Error::Dds(format!("publish on {topic}: {e}"))),
        }
    }

    /// A transient-local reader of `ros_discovery_info` (rmw_dds_common): every participant's
    /// current list of ROS nodes, rclpy/rclcpp (Fast DDS) and ros2-client alike.
    pub fn discovery_reader(&self) -> Result<rustdds::no_key::DataReader<ParticipantEntitiesInfo, rustdds::CDRDeserializerAdapter<ParticipantEntitiesInfo>>> {
        use ros2_client::builtin_topics::ros_discovery as rd;
        let dp = self.ctx.domain_participant();
        let topic = dp
            .create_topic(rd::TOPIC_NAME.to_string(), rd::TYPE_NAME.to_string(), &rd::QOS_PUB, rustdds::TopicKind::NoKey)
            .map_err(Error::dds("ros_discovery_info topic"))?;
        let sub = dp.create_subscriber(&rd::QOS_PUB).map_err(Error::dds("subscriber"))?;
        sub.create_datareader_no_key_cdr(&topic, Some(rd::QOS_PUB.clone())).map_err(Error::dds("ros_discovery_info reader"))
    }

    /// Nodes that serve parameters, from the DDS-discovered reply writers
    /// `rr/<node>/get_parametersReply` (every rclcpp/rclpy node and every feed node has them).
    /// Unlike ros_discovery_info this needs no transient-local history, so it is as quick as
    /// topic matching.
    pub fn nodes_with_parameter_services(&self) -> Vec<String> {
        let mut v: Vec<String> = self
            .ctx
            .domain_participant()
            .discovered_writers()
            .iter()
            .filter_map(|w| {
                let t = &w.publication_topic_data.topic_name;
                t.strip_prefix("rr/")?.strip_suffix("/get_parametersReply").map(|n| format!("/{n}"))
            })
            .filter(|n| !n.rsplit('/').next().unwrap_or("").starts_with('_'))
            .collect();
        v.sort();
        v.dedup();
        v
    }

    /// Number of publishers discovered on a (resolved) topic, whatever their node.
    pub fn publisher_count(&self, resolved: &str) -> usize {
        self.node.publisher_count(resolved)
    }
}
