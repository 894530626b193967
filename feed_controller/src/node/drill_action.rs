//! The `feed/drill_cycle` action (`feed_msgs::topics::DRILL_CYCLE`): ros2-client's action server
//! in a task of its own, which only moves messages between DDS and the control loop. The loop
//! (with the drilling core) decides everything: whether a goal is accepted, what a cancel does,
//! when the cycle ends and with what result.
//!
//! ```text
//!  rclpy ActionClient ──send_goal──▶ serve ──ToLoop::Goal{reply}──▶ loop: validate, Ok / Err(reason)
//!                     ◀─accepted──── serve ◀─────────────reply───── (a refusal's reason goes to /rosout)
//!                     ──cancel─────▶ serve ──ToLoop::Cancel───────▶ loop: controlled retract
//!                     ◀─feedback──── serve ◀──FromLoop::Feedback─── loop, at drill.feedback_rate_hz
//!                     ◀─get_result── serve ◀──FromLoop::Finished─── loop: succeeded, canceled or aborted
//! ```
//!
//! A finished goal's result is always sent through `send_result_response` (also for an abort):
//! ros2-client's `abort_executing_goal` changes the status only and never answers the client's
//! pending get_result, which would then wait forever.

use std::sync::Arc;
use std::time::Duration;

use crate::drill::{DrillResult, Outcome};
use feed_msgs::action::{DrillCycleFeedback, DrillCycleGoal, DrillCycleResult};
use feed_msgs::topics::ActionSpec;
use feed_ros::action::{server_qos, Wire};
use feed_ros::{Logger, NodeShell};
use ros2_client::action::{AsyncActionServer, ExecutingGoalHandle, GoalEndStatus, GoalId};
use ros2_client::{ActionTypeName, MatchedReaders, ServiceMapping};
use tokio::sync::{mpsc, oneshot};

type Server = AsyncActionServer<Wire<DrillCycleGoal>, Wire<DrillCycleResult>, Wire<DrillCycleFeedback>>;

/// What the action task asks the loop.
#[derive(Debug)]
pub enum ToLoop {
    /// A new goal: the loop answers `Ok(())` (accepted; it runs from the next cycle) or
    /// `Err(reason)` (refused, nothing changed).
    Goal { id: GoalId, goal: DrillCycleGoal, reply: oneshot::Sender<Result<(), String>> },
    /// A client asked to cancel the goal `id`, which the loop is running.
    Cancel { id: GoalId },
}

/// What the loop tells the action task.
#[derive(Debug)]
pub enum FromLoop {
    Feedback { id: GoalId, feedback: DrillCycleFeedback },
    Finished { id: GoalId, status: GoalEndStatus, result: DrillCycleResult },
}

/// The loop's ends of the two channels.
pub struct LoopLink {
    pub requests: mpsc::Receiver<ToLoop>,
    pub events: mpsc::UnboundedSender<FromLoop>,
}

/// How long a finished goal's result waits for the client's get_result request (rclpy asks right
/// after the goal is accepted; a client that never asks must not hold the next result forever).
const RESULT_REQUEST_TIMEOUT: Duration = Duration::from_secs(60);

/// Creates the action server of `spec` on the shell's node (name resolved as a topic's: namespace
/// and remaps apply), spawns its task and returns the loop's ends of its channels.
pub fn start(shell: &mut NodeShell, spec: &ActionSpec) -> Result<LoopLink, String> {
    let name = shell.identity().resolve_name(spec.name).map_err(|e| e.to_string())?;
    let (package, ty) = spec.package_and_type();
    let server = shell
        .node_mut()
        .create_action_server(ServiceMapping::Enhanced, &name, &ActionTypeName::new(package, ty), server_qos())
        .map_err(|e| format!("action server {name}: {e}"))?;
    let (request_tx, requests) = mpsc::channel(8);
    let (events, event_rx) = mpsc::unbounded_channel();
    let matched = shell.node().matched_readers();
    tokio::spawn(serve(Arc::new(AsyncActionServer::new(server)), matched, request_tx, event_rx, shell.logger()));
    Ok(LoopLink { requests, events })
}

/// The goals the server has accepted and not yet finished (one, or two while one preempts).
struct Running {
    goals: Vec<ExecutingGoalHandle<Wire<DrillCycleGoal>>>,
}

impl Running {
    fn take(&mut self, id: GoalId) -> Option<ExecutingGoalHandle<Wire<DrillCycleGoal>>> {
        let i = self.goals.iter().position(|g| g.goal_id() == id)?;
        Some(self.goals.swap_remove(i))
    }
    fn get(&self, id: GoalId) -> Option<ExecutingGoalHandle<Wire<DrillCycleGoal>>> {
        self.goals.iter().find(|g| g.goal_id() == id).copied()
    }
}

async fn serve(
    server: Arc<Server>,
    matched: MatchedReaders,
    to_loop: mpsc::Sender<ToLoop>,
    mut events: mpsc::UnboundedReceiver<FromLoop>,
    log: Logger,
) {
    let mut running = Running { goals: Vec::new() };
    // Results go out one after another from a task of their own: each may wait for its client's
    // get_result, and the server must keep taking goals, cancels and feedback meanwhile.
    let (result_tx, mut result_rx) = mpsc::unbounded_channel::<(ExecutingGoalHandle<Wire<DrillCycleGoal>>, GoalEndStatus, DrillCycleResult)>();
    let results = {
        let server = server.clone();
        let log = log.clone();
        tokio::spawn(async move {
            while let Some((handle, status, result)) = result_rx.recv().await {
                let id = handle.goal_id();
                match tokio::time::timeout(RESULT_REQUEST_TIMEOUT, server.send_result_response(handle, status, Wire(result))).await {
                    Ok(Ok(())) => {}
                    Ok(Err(e)) => log.warn(&format!("drill cycle {id:?}: result not sent: {e:?}")),
                    Err(_) => log.warn(&format!(
                        "drill cycle {id:?}: no get_result request within {} s; result dropped",
                        RESULT_REQUEST_TIMEOUT.as_secs()
                    )),
                }
            }
        })
    };
    loop {
        tokio::select! {
            new = server.receive_new_goal() => {
                let handle = match new {
                    Ok(h) => h,
                    Err(e) => { log.warn(&format!("drill cycle goal request unreadable: {e:?}")); continue; }
                };
                let id = handle.goal_id();
                // The reply must reach the client (feed_ros::replies): the goal starts when the
                // client can hear that it was accepted.
                if !feed_ros::replies::client_matched(&matched, server.goal_response_writer_guid(), handle.request_id()).await {
                    log.debug(&format!("drill cycle goal {id:?}: the client's reply reader is not matched; answering anyway"));
                }
                let Some(Wire(goal)) = server.get_new_goal(handle) else { continue };
                let (reply, answer) = oneshot::channel();
                if to_loop.send(ToLoop::Goal { id, goal, reply }).await.is_err() {
                    break; // the loop has stopped
                }
                match answer.await {
                    Ok(Ok(())) => {
                        let accepted = match server.accept_goal(handle).await {
                            Ok(a) => a,
                            Err(e) => { log.warn(&format!("drill cycle {id:?}: accept failed: {e:?}")); continue; }
                        };
                        match server.start_executing_goal(accepted).await {
                            Ok(executing) => running.goals.push(executing),
                            Err(e) => log.warn(&format!("drill cycle {id:?}: cannot start executing: {e:?}")),
                        }
                    }
                    Ok(Err(reason)) => {
                        log.warn(&format!("drill cycle goal {id:?} rejected: {reason}"));
                        if let Err(e) = server.reject_goal(handle).await {
                            log.warn(&format!("drill cycle {id:?}: reject failed: {e:?}"));
                        }
                    }
                    Err(_) => break,
                }
            }
            cancel = server.receive_cancel_request() => {
                let cancel = match cancel {
                    Ok(c) => c,
                    Err(e) => { log.warn(&format!("drill cycle cancel request unreadable: {e:?}")); continue; }
                };
                let ids: Vec<GoalId> = cancel.goals().filter(|id| running.get(*id).is_some()).collect();
                if let Err(e) = server.respond_to_cancel_requests(&cancel, ids.iter().copied()).await {
                    log.warn(&format!("drill cycle cancel response failed: {e:?}"));
                }
                for id in ids {
                    if to_loop.send(ToLoop::Cancel { id }).await.is_err() {
                        return;
                    }
                }
            }
            event = events.recv() => match event {
                Some(FromLoop::Feedback { id, feedback }) => {
                    if let Some(handle) = running.get(id) {
                        if let Err(e) = server.publish_feedback(handle, Wire(feedback)).await {
                            log.debug(&format!("drill cycle {id:?}: feedback not published: {e:?}"));
                        }
                    }
                }
                Some(FromLoop::Finished { id, status, result }) => {
                    if let Some(handle) = running.take(id) {
                        let _ = result_tx.send((handle, status, result));
                    }
                }
                None => break,
            },
        }
    }
    drop(result_tx);
    let _ = results.await;
}

/// The core's result as the action's end status and result message.
pub fn result_msg(r: &DrillResult) -> (GoalEndStatus, DrillCycleResult) {
    let status = match r.outcome {
        Outcome::Succeeded => GoalEndStatus::Succeeded,
        Outcome::Cancelled => GoalEndStatus::Canceled,
        Outcome::Aborted(_) => GoalEndStatus::Aborted,
    };
    (status, crate::messages::drill_result(r))
}
