# The command the controller sends to the feed drive (or to the plant simulator).

# header.stamp: the stamp of the measurement (sensor_msgs/JointState) this command was computed
# from [s], so the receiver can measure the loop latency. header.frame_id: informative.
std_msgs/Header header

# Drive input voltage [V], after saturation.
float64 voltage

# The command planned for the next period [V] (at most one; empty: none): the drive applies it
# when no newer command has come by the time that period's answer is due (its sample or this
# command's successor was lost), instead of holding `voltage`, and holds it after that.
float64[<=1] planned_voltage
