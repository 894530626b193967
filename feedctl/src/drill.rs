//! `feedctl drill GOAL`: one `feed_msgs/action/DrillCycle` goal on `feed/drill_cycle`, as
//! `ros2 action send_goal --feedback` sends it: progress lines from the feedback (at every phase
//! change and every `--every` seconds), then the result. Ctrl-C cancels the goal (the controller
//! retracts) and waits for the result. Exit 0 when the cycle succeeded, 1 when it was rejected,
//! aborted or cancelled.
//!
//! Also measures, on this machine's clock, goal sent → accepted and goal sent → first motion (the
//! first `feed/controller_state` whose `drill_phase` is set: the first command of the cycle).

use crate::cli::DrillArgs;
use crate::error::{Error, Result};
use crate::session::Session;
use feed_msgs::action::{DrillCycleFeedback, DrillCycleGoal, DrillCycleResult};
use feed_msgs::msg::ControllerState;
use feed_msgs::topics;
use feed_ros::action::{client_qos, Wire};
use futures::StreamExt;
use ros2_client::action::{ActionClient, GoalStatusEnum};
use ros2_client::{ActionTypeName, Name, ServiceMapping};
use serde::Serialize;
use std::io::Write;
use std::time::{Duration, Instant};

type Client = ActionClient<Wire<DrillCycleGoal>, Wire<DrillCycleResult>, Wire<DrillCycleFeedback>>;

/// The goal from the YAML `ros2 action send_goal` takes (`"{surface_position: 0.02, depth: 0.01,
/// feed_rate: 0.002}"`): fields left out are 0, a field the goal does not have is an error.
pub fn parse_goal(text: &str) -> Result<DrillCycleGoal> {
    use serde_yaml_ng::{Mapping, Value};
    let usage = |e: String| Error::Usage(format!("goal '{text}': {e}"));
    let given: Mapping = match serde_yaml_ng::from_str(text).map_err(|e| usage(e.to_string()))? {
        Value::Mapping(m) => m,
        Value::Null => Mapping::new(),
        other => return Err(usage(format!("expected a mapping of the goal's fields, got {other:?}"))),
    };
    let Value::Mapping(mut all) = serde_yaml_ng::to_value(DrillCycleGoal::default()).map_err(|e| usage(e.to_string()))? else {
        unreachable!("a struct serialises to a mapping")
    };
    for (k, v) in given {
        if !all.contains_key(&k) {
            let fields: Vec<&str> = all.keys().filter_map(|k| k.as_str()).collect();
            return Err(usage(format!("{k:?} is not a field of the goal ({})", fields.join(", "))));
        }
        all.insert(k, v);
    }
    serde_yaml_ng::from_value(Value::Mapping(all)).map_err(|e| usage(e.to_string()))
}

/// What `--json` prints: the result, its status and the two latencies.
#[derive(Serialize)]
struct Report<'a> {
    status: &'a str,
    #[serde(flatten)]
    result: &'a DrillCycleResult,
    accepted_after_s: f64,
    first_motion_after_s: Option<f64>,
    feedback_messages: u64,
}

fn status_name(s: GoalStatusEnum) -> &'static str {
    match s {
        GoalStatusEnum::Succeeded => "succeeded",
        GoalStatusEnum::Canceled => "canceled",
        GoalStatusEnum::Aborted => "aborted",
        _ => "unknown",
    }
}

fn line(text: &str) -> Result<()> {
    let mut o = std::io::stdout().lock();
    writeln!(o, "{text}")?;
    o.flush()?;
    Ok(())
}

fn progress(t0: Instant, f: &DrillCycleFeedback) -> String {
    format!(
        "[{:7.3} s] {:<12} position {:8.4} mm  depth remaining {:8.4} mm  feed rate {:7.3} mm/s  r-y {:+8.4} mm  thrust {:6.3} V",
        t0.elapsed().as_secs_f64(),
        f.phase,
        f.position * 1e3,
        f.depth_remaining * 1e3,
        f.feed_rate * 1e3,
        f.tracking_error * 1e3,
        f.thrust_estimate
    )
}

pub async fn drill(s: &mut Session, a: &DrillArgs) -> Result<()> {
    let goal = parse_goal(&a.goal)?;
    let action = s.resolve(topics::DRILL_CYCLE.name)?;
    let name = Name::parse(&action).map_err(|e| Error::Usage(format!("{action}: {e}")))?;
    let (package, ty) = topics::DRILL_CYCLE.package_and_type();
    let client: Client = s
        .node
        .create_action_client(ServiceMapping::Enhanced, &name, &ActionTypeName::new(package, ty), client_qos())
        .map_err(Error::dds(&format!("action client {action}")))?;
    let state_topic = s.resolve(topics::CONTROLLER_STATE.name)?;
    let states = s.subscription_on(&topics::CONTROLLER_STATE, &feed_ros::qos::best_effort())?;
    let timeout = s.timeout;
    let wait = |what: String| Error::Timeout { what, timeout };
    tokio::time::timeout(timeout, async {
        client.goal_client().wait_for_service(&s.node).await;
        client.result_client().wait_for_service(&s.node).await;
    })
    .await
    .map_err(|_| wait(format!("the action server {action}")))?;
    s.wait_until(&format!("a publisher on {state_topic}"), || states.get_publisher_count(&s.node) > 0).await?;

    let t0 = Instant::now();
    // Goal sent → first motion: the first state of the cycle, watched from before the goal goes out.
    let mut first_motion = Box::pin(async {
        let stream = states.async_stream();
        tokio::pin!(stream);
        while let Some(m) = stream.next().await {
            if let Ok((ControllerState { drill_phase, .. }, _)) = m {
                if !drill_phase.is_empty() {
                    return Some(t0.elapsed());
                }
            }
        }
        None
    });
    let (goal_id, response) = tokio::time::timeout(timeout, client.async_send_goal(Wire(goal.clone())))
        .await
        .map_err(|_| wait(format!("the answer of {action} to the goal")))?
        .map_err(|e| Error::Dds(format!("send_goal: {e:?}")))?;
    let accepted_after = t0.elapsed();
    if !response.accepted {
        return Err(Error::Refused(format!(
            "goal rejected by {action} (the reason is on /rosout: feedctl status, or the controller's log)"
        )));
    }
    line(&format!("goal {goal_id:?} accepted after {:.1} ms: {}", accepted_after.as_secs_f64() * 1e3, serde_json::to_string(&goal).unwrap_or_default()))?;

    let result = client.async_request_result(goal_id);
    tokio::pin!(result);
    let feedback = client.feedback_stream(goal_id);
    tokio::pin!(feedback);
    let shutdown = feed_ros::shutdown_signal().map_err(|e| Error::Dds(format!("signal handlers: {e}")))?;
    tokio::pin!(shutdown);
    let mut first_motion_after = None;
    let mut last_phase = String::new();
    let mut last_line = Instant::now() - Duration::from_secs(3600);
    let mut count = 0u64;
    let mut cancelling = false;
    let (status, result) = loop {
        tokio::select! {
            r = &mut result => break r.map_err(|e| Error::Dds(format!("get_result: {e:?}")))?,
            t = &mut first_motion, if first_motion_after.is_none() => {
                first_motion_after = Some(t);
                if let Some(t) = t {
                    line(&format!("first motion {:.1} ms after the goal was sent", t.as_secs_f64() * 1e3))?;
                }
            }
            Some(f) = feedback.next() => {
                let Ok(Wire(f)) = f else { continue };
                count += 1;
                if f.phase != last_phase || last_line.elapsed().as_secs_f64() >= a.every {
                    line(&progress(t0, &f))?;
                    last_phase.clone_from(&f.phase);
                    last_line = Instant::now();
                }
            }
            _ = &mut shutdown, if !cancelling => {
                cancelling = true;
                line("interrupted: cancelling the goal (the axis retracts)")?;
                client.async_cancel_goal(goal_id, ros2_client::builtin_interfaces::Time::ZERO).await.map_err(|e| Error::Dds(format!("cancel: {e:?}")))?;
            }
        }
    };
    let Wire(result) = result;
    let status = status_name(status);
    if a.json {
        let report = Report {
            status,
            result: &result,
            accepted_after_s: accepted_after.as_secs_f64(),
            first_motion_after_s: first_motion_after.flatten().map(|d| d.as_secs_f64()),
            feedback_messages: count,
        };
        line(&serde_json::to_string(&report).map_err(|e| Error::Dds(e.to_string()))?)?;
    } else {
        line(&format!(
            "result: {status}\n  message: {:?}\n  depth_reached: {} m\n  depth_error: {} m\n  max_overshoot: {} m\n  feed_rate_ripple: {} m/s\n  cycle_time: {} s",
            result.message,
            result.depth_reached,
            result.depth_error,
            result.max_overshoot,
            result.feed_rate_ripple,
            result.cycle_time
        ))?;
    }
    match status {
        "succeeded" => Ok(()),
        _ => Err(Error::Refused(format!("the cycle did not succeed: {}", result.message))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn goal_yaml_as_ros2_action_send_goal_takes_it() {
        let g = parse_goal("{surface_position: 0.02, depth: 0.01, feed_rate: 0.002, dwell_time: 0.2, retract_position: -0.001}").unwrap();
        assert_eq!((g.surface_position, g.depth, g.feed_rate, g.dwell_time, g.retract_position), (0.02, 0.01, 0.002, 0.2, -0.001));
        assert_eq!((g.approach_clearance, g.rapid_velocity, g.peck_depth), (0.0, 0.0, 0.0));
        assert_eq!(parse_goal("").unwrap(), DrillCycleGoal::default());
        let e = parse_goal("{depht: 0.01}").unwrap_err().to_string();
        assert!(e.contains("\"depht\"") && e.contains("not a field") && e.contains("peck_depth"), "{e}");
        assert!(parse_goal("{depth: deep}").is_err());
        assert!(parse_goal("[1, 2]").is_err());
    }
}
