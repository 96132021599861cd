//! Reading image files into 8-bit grey, with limits (filled in by the analysis CLI work).

use serde::{Deserialize, Serialize};

use crate::params::ParamError;

/// Limits on, and conversion of, input images (`[image]` in the config).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ImageLimits {
    /// Largest accepted width (px); a little above the sensor's 2452.
    pub max_width: u32,
    /// Largest accepted height (px); a little above the sensor's 2056.
    pub max_height: u32,
    /// For 16-bit images: the bit depth the data really has (e.g. 12), used to
    /// scale to 8 bits; `0` scales by the image's actual range.
    pub bit_depth: u8,
}

impl Default for ImageLimits {
    fn default() -> Self {
        ImageLimits {
            max_width: 4096,
            max_height: 4096,
            bit_depth: 0,
        }
    }
}

impl ImageLimits {
    /// Checks the values, naming the first bad key.
    pub fn validate(&self) -> Result<(), ParamError> {
        if self.max_width == 0 || self.max_width > 65_536 {
            return Err(ParamError::new(
                "max_width",
                format!("must be within 1..=65536, got {}", self.max_width),
            ));
        }
        if self.max_height == 0 || self.max_height > 65_536 {
            return Err(ParamError::new(
                "max_height",
                format!("must be within 1..=65536, got {}", self.max_height),
            ));
        }
        if !(self.bit_depth == 0 || (8..=16).contains(&self.bit_depth)) {
            return Err(ParamError::new(
                "bit_depth",
                format!("must be 0 (actual range) or 8..=16, got {}", self.bit_depth),
            ));
        }
        Ok(())
    }
}
