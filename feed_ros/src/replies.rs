//! Service replies that reach the client: wait until the reply's writer has matched the client.
//!
//! A client calls as soon as it has matched our request reader and response writer. Our
//! discovery, on a loaded machine, may match the client's response reader only later (each side
//! processes the other's endpoints on its own), and a reply written before our writer matched
//! that reader is never delivered (the topic is Volatile): the client waits forever (`ros2 param
//! get` with our discovery lagging: 13 of 40 unanswered). rmw_fastrtps' servers wait the same
//! way before they reply.

use ros2_client::dds::rustdds::GUID;
use ros2_client::{MatchedReaders, RmwRequestId};
use std::time::{Duration, Instant};

/// How long a reply waits at most. Discovery can lag seconds behind; a client that left costs
/// the requests behind its own this much once.
pub const CLIENT_MATCH_WAIT: Duration = Duration::from_secs(2);
const POLL: Duration = Duration::from_millis(2);

/// Waits until `response_writer` has matched a reader of the participant that sent request
/// `id`, at most `CLIENT_MATCH_WAIT`. The request's id names the client's response reader
/// (Fast DDS clients) or its request writer (ros2-client): either way its participant. `false`
/// when the wait ran out (the caller replies anyway: the client may still match in time).
pub async fn client_matched(matched: &MatchedReaders, response_writer: GUID, id: RmwRequestId) -> bool {
    let client = GUID::from(id.writer_gid).prefix;
    let started = Instant::now();
    while !matched.any(response_writer, |r| r.prefix == client) {
        if started.elapsed() >= CLIENT_MATCH_WAIT {
            return false;
        }
        tokio::time::sleep(POLL).await;
    }
    true
}
