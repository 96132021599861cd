//! Synthetic polarised-backlight fibre scenes with exact ground truth.
