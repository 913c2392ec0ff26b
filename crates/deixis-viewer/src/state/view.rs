//! View state of the frame view: zoom and pan (never saved), and the
//! mapping between image and screen coordinates.

use egui::{Pos2, Rect, Vec2};

pub const MIN_ZOOM: f32 = 0.05;
pub const MAX_ZOOM: f32 = 64.0;

/// Zoom and pan: which image point sits at the centre of the view, and how
/// many screen points one image pixel covers. Kept when the frame changes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewTransform {
    pub centre_in_image: Pos2,
    pub screen_per_image_px: f32,
    /// Keep the image fitted to the view (at start and after `F`, until the
    /// user zooms or pans), so resizing the window or panels refits it.
    pub keep_fitted: bool,
}

impl Default for ViewTransform {
    fn default() -> Self {
        Self { centre_in_image: Pos2::ZERO, screen_per_image_px: 1.0, keep_fitted: true }
    }
}

impl ViewTransform {
    pub fn screen_from_image(&self, view: Rect, point_in_image: Pos2) -> Pos2 {
        view.center() + (point_in_image - self.centre_in_image) * self.screen_per_image_px
    }

    pub fn image_from_screen(&self, view: Rect, point_on_screen: Pos2) -> Pos2 {
        self.centre_in_image + (point_on_screen - view.center()) / self.screen_per_image_px
    }

    /// The image's rectangle on screen.
    pub fn image_rect_on_screen(&self, view: Rect, image_size_px: Vec2) -> Rect {
        Rect::from_min_max(self.screen_from_image(view, Pos2::ZERO), self.screen_from_image(view, image_size_px.to_pos2()))
    }

    /// The whole image in the view, centred.
    pub fn fit(&mut self, view: Rect, image_size_px: Vec2) {
        let z = (view.width() / image_size_px.x).min(view.height() / image_size_px.y);
        self.screen_per_image_px = z.clamp(MIN_ZOOM, MAX_ZOOM);
        self.centre_in_image = (image_size_px / 2.0).to_pos2();
    }

    /// One image pixel per screen point, keeping the centre.
    pub fn one_to_one(&mut self) {
        self.keep_fitted = false;
        self.screen_per_image_px = 1.0;
    }

    /// Zooms by `factor` keeping the image point under `anchor_on_screen` fixed.
    pub fn zoom_about(&mut self, view: Rect, anchor_on_screen: Pos2, factor: f32) {
        self.keep_fitted = false;
        let anchor_in_image = self.image_from_screen(view, anchor_on_screen);
        self.screen_per_image_px = (self.screen_per_image_px * factor).clamp(MIN_ZOOM, MAX_ZOOM);
        self.centre_in_image = anchor_in_image - (anchor_on_screen - view.center()) / self.screen_per_image_px;
    }

    /// Moves the image with a drag of `delta_on_screen`.
    pub fn pan(&mut self, delta_on_screen: Vec2) {
        self.keep_fitted = false;
        self.centre_in_image -= delta_on_screen / self.screen_per_image_px;
    }
}

/// Everything about looking at the frame that is not saved.
#[derive(Clone, Debug, Default)]
pub struct ViewState {
    pub transform: ViewTransform,
    /// The image pixel under the cursor.
    pub hover_in_image: Option<Pos2>,
    /// The object colour the eyedropper picks for, while it is active.
    pub eyedropper: Option<usize>,
    /// Where an eyedropper drag started.
    pub pick_start_in_image: Option<Pos2>,
    /// The frame view's rectangle on screen in the last frame.
    pub last_view_on_screen: Option<Rect>,
    pub annotate: AnnotateState,
    /// The GWR node under the cursor, and how nodes are coloured.
    pub hovered_node: Option<usize>,
    pub node_colour: deixis::overlay::topology::NodeColour,
    /// The typed-path field, when open: what the path is for, and the text.
    pub path_prompt: Option<(crate::command::PathPurpose, String)>,
    /// The name typed for saving a parameter set.
    pub parameter_set_name: String,
}

/// Annotation mode: what is selected and what a drag is doing.
#[derive(Clone, Debug)]
pub struct AnnotateState {
    pub on: bool,
    pub selected_box: Option<usize>,
    /// The colour a new box gets.
    pub label: String,
    pub drag: Option<BoxDrag>,
    /// An interval end being dragged on the timeline: (interval, first end?, group).
    pub band_drag: Option<(usize, bool, u64)>,
    next_group: u64,
    /// Painting skin labels instead of editing boxes.
    pub skin_mode: bool,
    pub brush: deixis::annotation::skin_labels::Brush,
    pub brush_radius_px: f64,
    /// A skin stroke is being painted.
    pub painting: bool,
}

impl Default for AnnotateState {
    fn default() -> Self {
        Self {
            on: false,
            selected_box: None,
            label: "red".into(),
            drag: None,
            band_drag: None,
            next_group: 1,
            skin_mode: false,
            brush: deixis::annotation::skin_labels::Brush::Skin,
            brush_radius_px: 10.0,
            painting: false,
        }
    }
}

impl AnnotateState {
    /// A fresh undo group for one drag.
    pub fn new_group(&mut self) -> u64 {
        self.next_group += 1;
        self.next_group
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum BoxDrag {
    /// Resizing or moving box `index` from its shape when the drag began.
    Edit { index: usize, handle: deixis::annotation::boxes::Handle, start_in_image: Pos2, original: deixis::geometry::BoxPx, group: u64 },
    /// Drawing a new box from this corner.
    Draw { start_in_image: Pos2 },
}

/// How a box drag begins, as the frame view saw it; the root adds the undo group.
#[derive(Clone, Debug, PartialEq)]
pub enum BoxDragStart {
    Edit { index: usize, handle: deixis::annotation::boxes::Handle, start_in_image: Pos2, original: deixis::geometry::BoxPx },
    Draw { start_in_image: Pos2 },
}

impl AnnotateState {
    /// Starts a box drag; an edit gets a fresh undo group.
    pub fn begin_drag(&mut self, start: BoxDragStart) {
        self.drag = Some(match start {
            BoxDragStart::Edit { index, handle, start_in_image, original } => {
                BoxDrag::Edit { index, handle, start_in_image, original, group: self.new_group() }
            }
            BoxDragStart::Draw { start_in_image } => BoxDrag::Draw { start_in_image },
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn view() -> Rect {
        Rect::from_min_size(Pos2::new(200.0, 30.0), Vec2::new(800.0, 600.0))
    }

    #[test]
    fn fit_centres_the_whole_image() {
        let mut t = ViewTransform::default();
        t.fit(view(), Vec2::new(700.0, 950.0));
        let r = t.image_rect_on_screen(view(), Vec2::new(700.0, 950.0));
        assert!((r.height() - 600.0).abs() < 1e-3 && (r.center() - view().center()).length() < 1e-3);
        assert!(t.keep_fitted, "stays fitted until the user zooms or pans");
        t.pan(Vec2::new(1.0, 0.0));
        assert!(!t.keep_fitted);
    }

    proptest! {
        #[test]
        fn screen_and_image_coordinates_invert(x in -500.0f32..1500.0, y in -500.0f32..1500.0, z in 0.1f32..20.0) {
            let t = ViewTransform { centre_in_image: Pos2::new(350.0, 475.0), screen_per_image_px: z, keep_fitted: false };
            let p = Pos2::new(x, y);
            let back = t.image_from_screen(view(), t.screen_from_image(view(), p));
            prop_assert!((back - p).length() < 1e-2);
        }

        #[test]
        fn zooming_keeps_the_point_under_the_cursor(ax in 200.0f32..1000.0, ay in 30.0f32..630.0, f in 0.2f32..5.0) {
            let mut t = ViewTransform { centre_in_image: Pos2::new(300.0, 400.0), screen_per_image_px: 0.7, keep_fitted: false };
            let anchor = Pos2::new(ax, ay);
            let before = t.image_from_screen(view(), anchor);
            t.zoom_about(view(), anchor, f);
            prop_assert!((t.image_from_screen(view(), anchor) - before).length() < 1e-2);
        }
    }

    #[test]
    fn panning_moves_the_image_with_the_pointer() {
        let mut t = ViewTransform { centre_in_image: Pos2::new(100.0, 100.0), screen_per_image_px: 2.0, keep_fitted: false };
        let p = t.screen_from_image(view(), Pos2::new(50.0, 60.0));
        t.pan(Vec2::new(10.0, -4.0));
        assert!((t.screen_from_image(view(), Pos2::new(50.0, 60.0)) - (p + Vec2::new(10.0, -4.0))).length() < 1e-4);
    }
}
