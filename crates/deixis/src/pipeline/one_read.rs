//! The skin and objects stages of a lone frame in one read of it: the
//! objects' HSV pass takes the skin refit's samples on its way
//! ([`ColorPass::masks_and_samples`]), then the refit learns from them and
//! the colours are cleaned. Everything equals the two stages run apart
//! (tested); only the frame is read once instead of twice, which saved
//! ~35 µs of ~0.93 ms a 700×950 frame on one core.
//!
//! It applies where both stages start from the frame itself: no recording's
//! objects memory or earlier analysis of the frame, the skin refitted on
//! this frame (not carried over from the last one, not learnt from the
//! landmarks).

use std::sync::Arc;
use std::time::Instant;

use image::RgbImage;

use super::{ms_since, AdaptedSkin, Analyzer, FrameContext, ObjectCandidates, StageTimes};
use crate::geometry::Point;
use crate::vision::mask::BitMask;
use crate::vision::skin_adapt::{refit_table_from_samples, SkinAdaptation};

impl Analyzer {
    /// Whether [`Self::skin_and_objects_in_one_read`] applies to this frame.
    pub(super) fn one_read_applies(&self, ctx: &FrameContext, hulls: &[Vec<Point>], remembers_objects: bool) -> bool {
        let sp = &self.params.skin;
        !remembers_objects
            && ctx.same_frame.is_none()
            && hulls.is_empty()
            && sp.adaptation == SkinAdaptation::Refit
            && self.carried_skin(ctx).is_none()
    }

    /// The skin correction and the objects stage of `img`, as
    /// `adapted_skin` and `objects_stage` make them, the frame read once;
    /// the pass counts to the objects stage's time, the refit to the skin's.
    pub(super) fn skin_and_objects_in_one_read(
        &self,
        img: &RgbImage,
        times: &mut StageTimes,
    ) -> (AdaptedSkin, Vec<BitMask>, Arc<ObjectCandidates>) {
        let sp = &self.params.skin;
        let t = Instant::now();
        let normalization = self.normalization();
        let gains = self.skin.gains_with(normalization, img);
        times.skin_ms += ms_since(t);
        let t = Instant::now();
        let (raw, samples) = self.color_pass.masks_and_samples(img, self.object_light(gains), gains);
        times.objects_ms += ms_since(t);
        let t = Instant::now();
        let (table, refit) = refit_table_from_samples(&samples, &self.skin, &self.refit_classes, sp.theta, &sp.refit);
        let skin = AdaptedSkin { gains, table: table.map(Arc::new), report: self.fresh_skin_report(normalization, Some(refit)) };
        times.skin_ms += ms_since(t);
        let t = Instant::now();
        let (masks, candidates) = self.cleaned_candidates(&raw);
        let objects = self.object_candidates(img, gains, candidates);
        times.objects_ms += ms_since(t);
        (skin, masks, objects)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Params;
    use crate::vision::skin::ChromaNormalization;

    /// The 12 shared frames, and each under a warm cast.
    fn frames() -> Vec<RgbImage> {
        let nico = concat!(env!("CARGO_MANIFEST_DIR"), "/../../datasets/nico/skin/images");
        let mut paths: Vec<_> = std::fs::read_dir(nico).expect("the shared frames").flatten().map(|f| f.path()).collect();
        paths.sort();
        let plain: Vec<RgbImage> = paths.iter().map(|p| crate::imageio::load_rgb(p).expect("a shared frame")).collect();
        let warm = plain.iter().map(|img| {
            let mut w = img.clone();
            w.pixels_mut().for_each(|p| p.0 = [(p.0[0] as f32 * 1.25).min(255.0) as u8, p.0[1], (p.0[2] as f32 * 0.7) as u8]);
            w
        });
        plain.iter().cloned().chain(warm).collect()
    }

    fn without_times(mut fa: super::super::FrameAnalysis) -> super::super::FrameAnalysis {
        fa.times = StageTimes::default();
        fa
    }

    /// Every result of a frame (masks, candidates, skin, hands, array) is
    /// the same in one read as with the stages apart, with the raw chroma
    /// and with grey-edge gains (which also correct the cubes' colours).
    #[test]
    fn one_read_equals_the_two_stages() {
        assert_eq!(frames().len(), 24, "the 12 shared frames, plain and warm");
        for normalization in [Some(ChromaNormalization::None), Some(ChromaNormalization::GreyEdge)] {
            let mut params = Params::default();
            params.skin.normalization = normalization;
            let analyzer = Analyzer::new(params, crate::vision::skin_file::load_any(None).expect("the built-in model"));
            let mut refitted = 0;
            for (k, img) in frames().iter().enumerate() {
                let ctx = FrameContext::default();
                assert!(analyzer.one_read_applies(&ctx, &[], false));
                let one = without_times(analyzer.analyze_vision_with(img, &ctx, None, true));
                let two = without_times(analyzer.analyze_vision_with(img, &ctx, None, false));
                refitted += one.skin_stage.refit.as_ref().is_some_and(|r| r.applied) as usize;
                assert_eq!(one, two, "frame {k}, {normalization:?}");
            }
            assert!(refitted >= 12, "the frame model was learnt on {refitted} frames of 24");
        }
    }

    /// It stands aside where a stage starts from something else.
    #[test]
    fn applies_only_where_both_stages_start_from_the_frame() {
        let analyzer = Analyzer::new(Params::default(), crate::vision::skin_file::load_any(None).expect("the built-in model"));
        let ctx = FrameContext::default();
        assert!(!analyzer.one_read_applies(&ctx, &[], true), "a recording's objects memory");
        assert!(!analyzer.one_read_applies(&ctx, &[vec![Point::new(1.0, 1.0)]], false), "skin learnt inside landmarks");
        let earlier = analyzer.analyze(&frames()[0], &[]);
        assert!(
            !analyzer.one_read_applies(&FrameContext { same_frame: Some(&earlier), ..Default::default() }, &[], false),
            "an earlier analysis"
        );
        let carried = earlier.adapted_skin.as_deref().expect("the skin correction");
        let tracked = FrameContext { previous_skin: Some(carried), last_hand_boxes: &[[0, 0, 10, 10]], ..Default::default() };
        assert!(!analyzer.one_read_applies(&tracked, &[], false), "the last frame's skin carried over");
        let mut params = Params::default();
        params.skin.adaptation = SkinAdaptation::None;
        assert!(!Analyzer::new(params, crate::vision::skin_file::load_any(None).expect("model")).one_read_applies(&ctx, &[], false));
    }
}
