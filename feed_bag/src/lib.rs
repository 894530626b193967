//! feed_bag
