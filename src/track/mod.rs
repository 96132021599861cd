//! Stable fibre identities across frames.
