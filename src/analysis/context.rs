//! What every blob's inspection needs from the whole image: the
//! [`BlobContext`] that the whole image's passes make once and each blob's
//! passes read (on any thread), with the questions about the labelled image
//! that those passes ask of it.

use image::GrayImage;

use super::geometry;
use super::grasp::GraspRules;
use super::label::Labelling;
use crate::analysis::params::{AnalysisParams, PixelParams};

/// What every blob's inspection needs from the whole image.
pub(super) struct BlobContext<'a> {
    /// The labelled image: the blob's runs, and its neighbours for the
    /// clearance and the tips.
    pub(super) lab: &'a Labelling,
    /// The grey image (inverted for dark fibres), sampled sub-pixel for the
    /// centroid, the widths and the tips.
    pub(super) grey: &'a GrayImage,
    /// The parameters, in pixels.
    pub(super) pp: &'a PixelParams,
    /// The background's grey level: the bottom of the half-maximum widths
    /// and of the tips' contrast.
    pub(super) background: f64,
    /// The threshold T as a grey level.
    pub(super) level: f64,
    /// The grasp search's rules, made once from the parameters.
    pub(super) rules: GraspRules,
    /// The scale, for the lengths reported in µm.
    pub(super) um_per_px: f64,
    /// The parameters as configured (µm, by their keys), for the reasons.
    pub(super) params: &'a AnalysisParams,
    /// Per blob, whether it is a part of a blob divided along a valley: it
    /// lies beside the part it was divided from, so its clearance is tested
    /// before its shape and width, which the cut's ragged edge and the
    /// neighbour's light beyond it can mislead.
    pub(super) divided: &'a [bool],
}

impl BlobContext<'_> {
    /// Pixels to µm.
    pub(super) fn um(&self, px: f64) -> f64 {
        px * self.um_per_px
    }

    /// The Feret diameter (px, pixel centres) of blob `q`'s pixels at or
    /// above T; 0 if it has none.
    pub(super) fn extent_at_level(&self, q: usize) -> f64 {
        let mut pts = Vec::new();
        let mut row: Option<(u32, u32, u32)> = None;
        let mut flush = |r: Option<(u32, u32, u32)>| {
            if let Some((y, a, z)) = r {
                pts.push([a as f64, y as f64]);
                if z != a {
                    pts.push([z as f64, y as f64]);
                }
            }
        };
        for [x, y] in self.lab.blob_pixels(q) {
            if (self.grey.get_pixel(x, y)[0] as f64) < self.level {
                continue;
            }
            row = match row {
                Some((ry, a, _)) if ry == y => Some((y, a, x)),
                other => {
                    flush(other);
                    Some((y, x, x))
                }
            };
        }
        flush(row);
        geometry::diameter(&geometry::convex_hull_of_rows(&pts))
    }

    /// The blob whose run holds pixel (x, y), if any.
    pub(super) fn blob_at(&self, x: f64, y: f64) -> Option<usize> {
        if x < 0.0 || y < 0.0 || y >= self.lab.height as f64 || x >= self.lab.width as f64 {
            return None;
        }
        let (x, y) = (x as u32, y as u32);
        self.lab
            .row(y)
            .find(|(r, _)| r.x0 <= x && x <= r.x1)
            .map(|(_, b)| b as usize)
    }
}
