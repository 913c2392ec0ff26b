//! One renderer per recording, whatever its style: the still part is
//! prepared on first use and shared by all frames.

use std::sync::OnceLock;

use image::RgbImage;

use super::gesture::{Scenario, Style};
use super::photo::{compose, AssetsError, PhotoAssets};
use super::scene;

enum Still {
    Flat(RgbImage),
    Photo(compose::Prepared),
}

pub struct Renderer {
    scenario: Scenario,
    still: OnceLock<Result<Still, AssetsError>>,
}

impl Renderer {
    pub fn new(scenario: Scenario) -> Self {
        Renderer { scenario, still: OnceLock::new() }
    }

    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    fn still(&self) -> Result<&Still, AssetsError> {
        self.still
            .get_or_init(|| match self.scenario.style {
                Style::Flat => Ok(Still::Flat(scene::render_background(&self.scenario.scene_at(0)))),
                Style::Photo => PhotoAssets::bundled().map(|a| Still::Photo(compose::prepare(&self.scenario, a))),
            })
            .as_ref()
            .map_err(Clone::clone)
    }

    /// Frame `n` (any `n`; the scenario's hand timeline decides what it shows).
    /// Fails only when the photographic style's bundled assets do not decode.
    pub fn frame(&self, n: usize) -> Result<RgbImage, AssetsError> {
        Ok(match self.still()? {
            Still::Flat(bg) => scene::render_over(bg, &self.scenario.scene_at(n)),
            Still::Photo(p) => compose::render(&self.scenario, p, n),
        })
    }
}
