//! The vendored ros2-client's `wait_for_service` building blocks, `ReaderWait` and `WriterWait`
//! (third_party/README.md): a wait ends when its endpoint has matched, whichever events reached it.
//!
//! The Spinner updates its match maps, then `try_send`s one event per match into each waiter's
//! 8-deep channel, dropping it when the channel is full. A discovery burst (a node's dozen
//! endpoints matched at once, before the waiting task runs) fills a waiter's channel with
//! declarations of the other kind and drops the one of the awaited match.

use std::collections::{BTreeMap, BTreeSet};
use std::sync::{Arc, Mutex};

use futures::stream::{self, StreamExt};
use futures::FutureExt;
use ros2_client::{EntityKind, GraphEntity, GraphEvent, NodeEvent, ReaderWait, WriterWait};
use rustdds::GUID;

fn guid(n: u8) -> GUID {
    GUID::from_bytes([n; 16])
}

fn declared(kind: EntityKind) -> NodeEvent {
    NodeEvent::Graph(GraphEvent::EntityDeclared(GraphEntity { kind, node_name: "guid:9".into(), name: None, type_name: None }))
}

/// What a waiter's full channel holds after the burst: eight declarations of `kind`, then nothing
/// more for now (the awaited match's own event was the ninth and was dropped).
fn full_channel_of(kind: EntityKind) -> stream::BoxStream<'static, NodeEvent> {
    stream::iter((0..8).map(move |_| declared(kind))).chain(stream::pending()).boxed()
}

type Matches = Arc<Mutex<BTreeMap<GUID, BTreeSet<GUID>>>>;

fn matched(local: GUID, remote: GUID) -> Matches {
    Arc::new(Mutex::new(BTreeMap::from([(local, BTreeSet::from([remote]))])))
}

#[test]
fn a_reader_wait_ends_though_its_matchs_event_was_dropped() {
    let wait = ReaderWait::Wait {
        this_writer: guid(1),
        writers_to_remote_readers: matched(guid(1), guid(2)),
        status_event_stream: full_channel_of(EntityKind::Publisher),
    };
    assert_eq!(wait.now_or_never(), Some(()), "the request writer's match was missed: wait_for_service hangs");
}

#[test]
fn a_writer_wait_ends_though_its_matchs_event_was_dropped() {
    let wait = WriterWait::Wait {
        this_reader: guid(1),
        readers_to_remote_writers: matched(guid(1), guid(2)),
        status_event_stream: full_channel_of(EntityKind::Subscription),
    };
    assert_eq!(wait.now_or_never(), Some(()), "the response reader's match was missed: wait_for_service hangs");
}

#[test]
fn a_wait_without_a_match_goes_on() {
    let others = matched(guid(3), guid(2));
    let reader_wait = ReaderWait::Wait {
        this_writer: guid(1),
        writers_to_remote_readers: Arc::clone(&others),
        status_event_stream: full_channel_of(EntityKind::Subscription),
    };
    assert_eq!(reader_wait.now_or_never(), None, "a reader wait ended with only another writer matched");
    let writer_wait = WriterWait::Wait {
        this_reader: guid(1),
        readers_to_remote_writers: others,
        status_event_stream: full_channel_of(EntityKind::Publisher),
    };
    assert_eq!(writer_wait.now_or_never(), None, "a writer wait ended with only another reader matched");
}

#[test]
fn a_wait_ends_when_the_match_comes_later() {
    let matches: Matches = Arc::default();
    let (tx, rx) = futures::channel::mpsc::unbounded();
    let mut wait = ReaderWait::Wait {
        this_writer: guid(1),
        writers_to_remote_readers: Arc::clone(&matches),
        status_event_stream: rx.boxed(),
    };
    assert_eq!((&mut wait).now_or_never(), None);
    matches.lock().unwrap().insert(guid(1), BTreeSet::from([guid(2)]));
    tx.unbounded_send(declared(EntityKind::Subscription)).unwrap();
    assert_eq!(wait.now_or_never(), Some(()));
}
