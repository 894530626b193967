//! feed_msgs
