//! The nominal plant model of Eq. 4–6, in the paper's units (mm, V, s): [`feed_model`]'s one
//! definition, in the unit the design and the laws work in.

pub use feed_model::StateSpace3;

/// The identified speed loop `Gv(s) = gain / (s² + a1·s + a0)` (volts in, mm/s out, Eq. 4), the
/// position plant `G(s) = Gv(s)/s` (Eq. 5) and the command limit, in mm: see [`feed_model::FeedModel`].
pub type PlantModel = feed_model::FeedModel<feed_model::Millimetre>;
