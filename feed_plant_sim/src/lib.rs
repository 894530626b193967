//! feed_plant_sim
