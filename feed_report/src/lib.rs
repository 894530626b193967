//! feed_report
