//! feed_ros
