//! The paper's evaluation (section 4) against synthetic ground truth.
