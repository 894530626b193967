//! Typed convenience over the raw writer and reader, for messages of `feed_msgs`.
use crate::{BagError, BagMessage, BagWriter, QosProfile, TopicId, TopicInfo};
use feed_msgs::topics::Topic;
use feed_msgs::RosMessage;

impl TopicInfo {
    /// One of the interface's topics as it resolves in namespace `ns`, with the QoS its
    /// publisher offers.
    pub fn for_topic<M: RosMessage>(topic: &Topic<M>, ns: &str) -> TopicInfo {
        TopicInfo::for_type::<M>(&topic.in_namespace(ns), topic.publisher_qos.into())
    }

    /// The topic description of message type `M` (type name, schema with dependencies, hash).
    pub fn for_type<M: RosMessage>(name: &str, qos: QosProfile) -> TopicInfo {
        TopicInfo {
            name: name.to_string(),
            type_name: M::TYPE_NAME.to_string(),
            schema_text: M::schema_text(),
            type_hash: M::type_hash().to_string(),
            qos,
        }
    }
}

impl BagWriter {
    /// Adds topic `name` carrying `M`.
    pub fn add_topic_for<M: RosMessage>(&mut self, name: &str, qos: QosProfile) -> Result<TopicId, BagError> {
        self.add_topic(TopicInfo::for_type::<M>(name, qos))
    }

    /// Serializes `msg` into a buffer the writer keeps (no allocation once it is large enough)
    /// and writes it. The topic must have been added for type `M`.
    pub fn write_msg<M: RosMessage>(&mut self, topic: TopicId, log_time_ns: u64, msg: &M) -> Result<(), BagError> {
        let expected = self.topic_type(topic)?;
        if expected != M::TYPE_NAME {
            return Err(BagError::TypeMismatch {
                topic: self.topic_name(topic)?.to_string(),
                expected: expected.to_string(),
                got: M::TYPE_NAME,
            });
        }
        let mut buf = std::mem::take(&mut self.scratch);
        let encoded = feed_msgs::try_to_cdr_into(msg, &mut buf);
        let result = match encoded {
            Ok(()) => self.write(topic, log_time_ns, &buf),
            Err(e) => Err(BagError::Encode { topic: self.topic_name(topic)?.to_string(), reason: e.to_string() }),
        };
        self.scratch = buf;
        result
    }
}

impl BagMessage {
    /// Decodes the message as `M`, checking the recorded type name first.
    pub fn decode<M: RosMessage>(&self) -> Result<M, BagError> {
        if &*self.type_name != M::TYPE_NAME {
            return Err(BagError::TypeMismatch {
                topic: self.topic.to_string(),
                expected: self.type_name.to_string(),
                got: M::TYPE_NAME,
            });
        }
        feed_msgs::from_cdr(&self.data)
            .map_err(|e| BagError::Decode { topic: self.topic.to_string(), reason: e.to_string() })
    }
}
