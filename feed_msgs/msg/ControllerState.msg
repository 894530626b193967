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

# MRAC adaptive parameter vector theta (unit of each element: V per unit of its regressor
# signal); empty for pole placement.
float64[] theta

# MRAC high-frequency gain estimate rho [1]; NaN for pole placement.
float64 rho

# True if the adaptation law is running (false when frozen, e.g. while saturated or timed out).
bool adaptation_enabled

# True if no measurement arrived within the timeout; the command is then 0 V.
bool measurement_timed_out

# Number of reference profiles or setpoints rejected as invalid since start [1].
uint64 rejected_references

# Control cycle counter since start [1].
uint64 cycle

# Time spent computing this cycle's command [s].
float64 compute_time

# Time from the measurement's stamp to the command being sent [s].
float64 loop_latency
