# The command the controller sends to the feed drive (or to the plant simulator).

# header.stamp: the stamp of the measurement (sensor_msgs/JointState) this command was computed
# from [s], so the receiver can measure the loop latency. header.frame_id: informative.
std_msgs/Header header

# Drive input voltage [V], after saturation.
float64 voltage
