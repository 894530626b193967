# The feed axis controller's state, published every control cycle. Units are SI (REP 103).

# header.stamp: the stamp of the measurement this cycle used [s].
std_msgs/Header header

# Active control law: pole_placement or mrac.
string controller

# MRAC structure: paper or relative_degree_3 (the configured one, also while pole placement runs).
string mrac_structure

# Reference position r [m].
float64 reference

# Reference velocity dr/dt [m/s].
float64 reference_velocity

# Measured position y [m].
float64 position

# Estimated velocity [m/s] (observer or filter).
float64 velocity_estimate

# Estimated acceleration [m/s^2] (observer or filter).
float64 acceleration_estimate

# Tracking error: reference - position [m].
float64 tracking_error

# Output of the MRAC reference model [m]; NaN for pole placement.
float64 reference_model_output

# Model error: position - reference-model output [m]; NaN for pole placement.
float64 model_error

# Applied command, after saturation [V].
float64 command

# Command before saturation [V].
float64 command_unsaturated

# True if the command was clipped this cycle.
bool saturated

# Adaptive parameter vector theta of the configured MRAC structure (mrac_structure), whatever
# law is active (unit of each element: V per unit of its regressor signal): 4 values for paper,
# 6 for relative_degree_3. Under pole placement the MRAC runs beside it without adapting, so
# theta is the held vector a switch to mrac would start from (mrac.theta_initial, or theta* of
# the model with mrac.rd3.warm_start_from_model).
float64[] theta

# High-frequency gain estimate rho [1] of the relative_degree_3 structure (the held one under
# pole placement, as theta); NaN when mrac_structure is paper, which has no rho.
float64 rho

# True if the active law adapts (mrac with mrac.adaptation_enabled); always false under pole
# placement. Adaptation still pauses on saturated samples.
bool adaptation_enabled

# True if no measurement arrived within the timeout; the command is then 0 V.
bool measurement_timed_out

# Number of reference profiles or setpoints rejected as invalid since start [1].
uint64 rejected_references

# Control cycle counter since start [1].
uint64 cycle

# Time spent computing this cycle's command [s].
float64 compute_time

# Time from the measurement's receipt to the command being sent [s]: this node's own part of the
# loop's latency (feed_plant_sim's stats_file has the whole round trip, sample to command).
float64 loop_latency

# Friction compensation included in the command [V] (friction_compensation.mode).
float64 friction_compensation

# Lumped input disturbance the extended-state observer estimates, beyond the friction
# compensation [V] (it runs whichever observer pole placement uses).
float64 disturbance_estimate

# Mean measured spacing of the samples [s], and true while it disagrees with rate_hz by > 5 %.
float64 measured_period
bool sample_period_mismatch

# MRAC divergence guard: times it tripped since start [1], and true while the law runs on its
# fallback (mrac.guard.fallback).
uint64 mrac_guard_trips
bool mrac_fallback_active

# The phase of the running drill cycle (feed/drill_cycle action): approach, feed, peck_retract,
# peck_return, dwell, retract; empty when no cycle runs. While one runs, reference profiles and
# setpoints are refused (counted in rejected_references).
string drill_phase
# Measurements refused by the plausibility check since start (outside the stroke plus
# plausibility.position_margin_m, a motion the axis cannot make, a stamp not newer or running
# ahead of the receipt clock) or as malformed [1]; no command answers a refused sample.
uint64 refused_joint_states

# Setpoints and reference profiles refused since start, per topic [1] (rejected_references is
# their sum, with refused reference.* parameter profiles).
uint64 refused_setpoints
uint64 refused_reference_profiles

# Interruptions of the loop longer than measurement_timeout_s since start (the controller or its
# measurement source stalled, the link went down) [1], and how long the last one lasted [s]
# (0 before the first; while one lasts, the time since the last accepted sample).
uint64 stalls
float64 last_stall_duration
