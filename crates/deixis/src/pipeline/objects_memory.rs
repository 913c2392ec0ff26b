//! The objects stage on a recording: the raw colour masks re-checked where
//! the frame changed ([`crate::vision::hsv_recheck`]), and each colour's
//! cleaned mask and cube candidates kept while its raw mask stays the same
//! (the hand moving over the table changes the red and yellow masks, rarely
//! the green one). Everything equals the stage run on the whole frame.

use crate::params::ObjectParams;
use crate::vision::hsv_pass::ColorPass;
use crate::vision::hsv_recheck::{HsvMemory, Recheck};
use crate::vision::mask::BitMask;
use crate::vision::objects::{clean_color_mask, cube_candidates, CubeCandidate};
use crate::vision::skin::ChromaGains;

/// What a recording's objects stage keeps from its last frame.
#[derive(Clone, Debug, Default)]
pub struct ObjectsMemory {
    hsv: HsvMemory,
    /// The parameters and light the colours below were made with.
    made_with: Option<(ObjectParams, Option<ChromaGains>)>,
    /// Per colour, in the parameters' order: the cleaned mask and its candidates.
    cleaned: Vec<BitMask>,
    candidates: Vec<Vec<CubeCandidate>>,
    /// What the re-check did on the last frame (`None` before the first,
    /// or when a frame's earlier analysis was reused instead).
    pub last_recheck: Option<Recheck>,
}

impl ObjectsMemory {
    /// The cleaned mask of every colour and the cube candidates in them
    /// (colour by colour), of `img` corrected by `gains` when given: the
    /// stage's result on the whole frame, remade only where it changed.
    pub fn stage(
        &mut self,
        pass: &ColorPass,
        params: &ObjectParams,
        img: &image::RgbImage,
        gains: Option<ChromaGains>,
    ) -> (Vec<BitMask>, Vec<CubeCandidate>) {
        let recheck = pass.masks_rechecked(img, gains, &mut self.hsv);
        self.last_recheck = Some(recheck);
        let kept = self.made_with.as_ref().is_some_and(|(p, g)| p == params && *g == gains);
        if !kept || !self.hsv.remembers() {
            // Made with other parameters, or nothing of this frame will be
            // compared with the next: keep nothing.
            (self.made_with, self.cleaned, self.candidates) = (None, Vec::new(), Vec::new());
        }
        let mut cleaned = std::mem::take(&mut self.cleaned);
        for (c, (color, raw)) in params.colors.iter().zip(self.hsv.masks()).enumerate() {
            if c < cleaned.len() && !recheck.color_changed(c) {
                continue;
            }
            let mask = clean_color_mask(raw, color, None);
            let found = cube_candidates(&mask, c, params.min_contour_points, &params.shape);
            if c < cleaned.len() {
                (cleaned[c], self.candidates[c]) = (mask, found);
            } else {
                cleaned.push(mask);
                self.candidates.push(found);
            }
        }
        let candidates = self.candidates.concat();
        if !self.hsv.remembers() {
            self.candidates.clear();
            return (cleaned, candidates);
        }
        if self.made_with.is_none() {
            self.made_with = Some((params.clone(), gains));
        }
        self.cleaned = cleaned.clone();
        (cleaned, candidates)
    }
}
