//! The acquisition thread, the bounded frame channel, the analysis worker and the latest-result slot.
