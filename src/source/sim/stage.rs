//! The simulated stage: where the demo's stage stands, in stage µm, shared
//! by the server (the `sim_jog` command moves it) and the simulated camera
//! (which draws the scene where the stage puts it).
//!
//! A neutral cell, so that the server holds no camera handle and the
//! camera knows no protocol: [`crate::service`] makes one for a simulated
//! camera in `drift` mode and hands it to both. It also says from which
//! frame a move is seen, so a client can wait for that frame.

use std::sync::{Arc, Mutex};

/// Farthest the simulated stage travels from its start along either axis
/// (µm): a metre, far beyond any image, so that only nonsense is refused.
pub const TRAVEL_UM: f64 = 1.0e6;

/// The stage's position and the camera's progress, changed together.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Cell {
    /// Where the stage stands (µm, stage coordinates; it starts at 0, 0).
    position_um: [f64; 2],
    /// The number of the next frame the camera draws: every frame from it
    /// on shows the stage where it stands now.
    next_seq: u64,
    /// Moves so far.
    jogs: u64,
}

/// A move of the simulated stage, as the mover learns of it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jogged {
    /// Where the stage stands now (µm).
    pub position_um: [f64; 2],
    /// Where it stood before the move (µm): where to put it back.
    pub from_um: [f64; 2],
    /// The first frame that shows it there; frames before it show it where
    /// it stood.
    pub shown_from_seq: u64,
}

/// The shared cell; clones share it.
#[derive(Debug, Clone, Default)]
pub struct SimStage(Arc<Mutex<Cell>>);

impl SimStage {
    /// A stage standing at 0, 0.
    pub fn new() -> Self {
        Self::default()
    }

    /// Moves the stage to `position_um`; the answer says from which frame
    /// on it is seen there.
    ///
    /// ```
    /// use fibregrasp::source::sim::SimStage;
    /// let stage = SimStage::new();
    /// assert_eq!(stage.for_frame(0), [0.0, 0.0]);
    /// let j = stage.jog([1500.0, -200.0]).unwrap();
    /// assert_eq!(j.shown_from_seq, 1);
    /// assert_eq!(stage.for_frame(1), [1500.0, -200.0]);
    /// assert!(stage.jog([f64::NAN, 0.0]).is_err());
    /// ```
    pub fn jog(&self, position_um: [f64; 2]) -> Result<Jogged, String> {
        if !position_um
            .iter()
            .all(|v| v.is_finite() && v.abs() <= TRAVEL_UM)
        {
            return Err(format!(
                "must be two finite stage coordinates in µm within ±{TRAVEL_UM:e}, \
                 got {position_um:?}"
            ));
        }
        let mut c = self.0.lock().unwrap_or_else(|p| p.into_inner());
        let from_um = c.position_um;
        c.position_um = position_um;
        c.jogs += 1;
        Ok(Jogged {
            position_um,
            from_um,
            shown_from_seq: c.next_seq,
        })
    }

    /// Where the stage stands for frame `seq`, which the camera is about to
    /// draw: a move made after this call is seen from the next frame.
    pub fn for_frame(&self, seq: u64) -> [f64; 2] {
        let mut c = self.0.lock().unwrap_or_else(|p| p.into_inner());
        c.next_seq = c.next_seq.max(seq + 1);
        c.position_um
    }

    /// Where the stage stands now, and how many moves it made (for `status`).
    pub fn position(&self) -> ([f64; 2], u64) {
        let c = self.0.lock().unwrap_or_else(|p| p.into_inner());
        (c.position_um, c.jogs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_move_is_seen_from_the_frame_after_the_one_being_drawn() {
        let stage = SimStage::new();
        let clone = stage.clone();
        assert_eq!(stage.for_frame(0), [0.0, 0.0]);
        assert_eq!(stage.for_frame(1), [0.0, 0.0]);
        // Frame 1 is being drawn: the move shows from frame 2.
        let j = clone.jog([10.0, 20.0]).unwrap();
        assert_eq!(j.shown_from_seq, 2);
        assert_eq!(stage.for_frame(2), [10.0, 20.0]);
        assert_eq!(stage.position(), ([10.0, 20.0], 1));
        assert!(clone.jog([0.0, 2.0e6]).unwrap_err().contains("µm"));
        assert_eq!(stage.position(), ([10.0, 20.0], 1));
    }
}
