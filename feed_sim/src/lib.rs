//! feed_sim
