//! `feed_sim --bag DIR`: the offline run recorded with the same topics, types and stamps a lockstep
//! DDS run has, through the same writer feed_recorder uses, so the same tools read both.

use std::path::{Path, PathBuf};

use feed_bag::{BagError, BagOptions, BagWriter, TopicId, TopicInfo};
use feed_controller::messages::controller_state_msg;
use feed_msgs::builtin_interfaces::Time;
use feed_msgs::msg::ReferenceProfile;
use feed_msgs::rosgraph_msgs::Clock;
use feed_msgs::std_msgs::Header;
use feed_msgs::topics::{self, Topic};
use feed_msgs::RosMessage;

use crate::{SimSetup, StepRecord};

/// A topic of the interface in the root namespace, as a lockstep run's recorder describes it.
fn topic<M: RosMessage>(t: &Topic<M>) -> TopicInfo {
    TopicInfo::for_topic(t, "/")
}

/// Writes a feed_sim run as a bag.
pub struct SimRecorder {
    writer: BagWriter,
    joint_states: TopicId,
    command: TopicId,
    controller_state: TopicId,
    clock: TopicId,
    cycle: u64,
    buffer: Vec<u8>,
}

impl SimRecorder {
    /// Creates the bag and writes the reference profile the run follows (at t = 0).
    pub fn create(dir: &Path, setup: &SimSetup) -> Result<SimRecorder, BagError> {
        let mut writer = BagWriter::create(dir, BagOptions::default())?;
        let reference_profile = writer.add_topic(topic(&topics::REFERENCE_PROFILE))?;
        let joint_states = writer.add_topic(topic(&topics::JOINT_STATES))?;
        let command = writer.add_topic(topic(&topics::COMMAND))?;
        let controller_state = writer.add_topic(topic(&topics::CONTROLLER_STATE))?;
        let clock = writer.add_topic(topic(&topics::CLOCK))?;
        let r = &setup.reference;
        let profile = ReferenceProfile {
            header: Header::default(),
            waveform: r.waveform.name().to_string(),
            amplitude: r.amplitude_m,
            frequency: r.frequency_hz,
            offset: r.offset_m,
            phase: r.phase_rad,
            duration: r.duration_s,
        };
        writer.write(reference_profile, 0, &feed_msgs::to_cdr(&profile))?;
        Ok(SimRecorder {
            writer,
            joint_states,
            command,
            controller_state,
            clock,
            cycle: 0,
            buffer: Vec::with_capacity(512),
        })
    }

    fn put<M: RosMessage>(&mut self, topic: TopicId, log_time_ns: u64, msg: &M) -> Result<(), BagError> {
        self.buffer.clear();
        feed_msgs::to_cdr_into(msg, &mut self.buffer);
        self.writer.write(topic, log_time_ns, &self.buffer)
    }

    /// Records one cycle: the measurement, the command and the state at the measurement's stamp,
    /// then the clock of the next period, in the order a lockstep DDS run publishes them.
    pub fn record(&mut self, step: &StepRecord) -> Result<(), BagError> {
        let stamp = Time::from_nanos(step.stamp_ns);
        let t = step.stamp_ns as u64;
        let joint = topics::feed_joint_state(stamp, step.measured_m);
        self.put(self.joint_states, t, &joint)?;
        // A replayed sample the DDS run's controller never answered has no command nor state.
        if step.answered {
            let command = feed_controller::messages::drive_command(joint.header.stamp, &step.output);
            self.put(self.command, t, &command)?;
            let state = controller_state_msg(stamp, &step.output, self.cycle);
            self.put(self.controller_state, t, &state)?;
            self.cycle += 1;
        }
        let next = (step.plant_after.time_s * 1e9).round() as i64;
        self.put(self.clock, next as u64, &Clock { clock: Time::from_nanos(next) })?;
        Ok(())
    }

    pub fn finish(self) -> Result<PathBuf, BagError> {
        let path = self.writer.path().to_path_buf();
        self.writer.finish()?;
        Ok(path)
    }
}
