//! A scenario: the cubes of one configuration, the person's look and the
//! gestures over time. Frame N's scene follows from it alone, so a scenario
//! of a few hundred bytes stands for a whole recording.
//!
//! A pointing gesture approaches from above (the finger extends on the way),
//! holds over its annotated interval with a small tremor, and retracts.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::scene::{Cube, HandForm, HandPose, Scene};
use crate::geometry::Point;
use crate::params::InvalidParameter;

pub const FORMAT: &str = "deixis-scenario";
pub const VERSION: u32 = 1;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GestureKind {
    /// Pointing at `target` over the hold interval.
    Point,
    /// Pointing somewhere outside the table area: no target.
    PointOutside,
    /// An open hand held over the table.
    OpenHand,
    /// A fist held over the table.
    Fist,
    /// The hand resting on the table's edge.
    Rest,
    /// An open hand waving from side to side.
    Wave,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gesture {
    pub kind: GestureKind,
    /// The cube pointed at (`Point` only).
    pub target: Option<String>,
    /// First and last frame of the hold (for `Point`: the pointing interval).
    pub hold: [usize; 2],
    pub approach_frames: usize,
    pub retract_frames: usize,
    /// Fingertip and finger direction during the hold.
    pub tip: Point,
    pub dir: Point,
    /// A second hand (the other arm, mirrored) doing the same, held here.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub other_tip: Option<Point>,
}

/// How the person and the light look in this recording.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Look {
    pub skin_rgb: [u8; 3],
    pub sleeve_rgb: [u8; 3],
    pub hand_scale: f64,
    pub light_gain: [f32; 3],
    pub noise_sigma: f32,
    pub tremor_px: f64,
}

/// How frames are made.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Style {
    /// Composited from plates and sprites of the authors' real frames.
    #[default]
    Photo,
    /// Drawn from shapes: uniform curtain and table, a cartoon hand.
    Flat,
}

/// The light and camera of a photographic recording.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Camera {
    /// The real frame whose plate, person and hand this recording shows.
    pub plate: usize,
    /// Colour temperature of the light the camera was not balanced for
    /// (6504 = as recorded; lower is warmer).
    pub kelvin: f64,
    /// Linear exposure factor.
    pub exposure: f64,
    /// Exposure drift: relative amplitude of a slow sine, and its period.
    pub drift: f64,
    pub drift_period_frames: f64,
    /// Sensor noise added to the (already noisy) real pixels, in levels.
    pub noise_sigma: f32,
    /// Motion blur while the hand moves.
    pub motion_blur: bool,
}

impl Default for Camera {
    fn default() -> Self {
        Camera { plate: 0, kelvin: 6504.0, exposure: 1.0, drift: 0.0, drift_period_frames: 300.0, noise_sigma: 0.0, motion_blur: true }
    }
}

impl Camera {
    /// Every number finite and in its range; the message names the field.
    pub fn validate(&self) -> Result<(), InvalidParameter> {
        let in_range = |v: f64, lo: f64, hi: f64| v.is_finite() && (lo..=hi).contains(&v);
        let fail = |field: &str, value: String, range: &str| {
            Err(InvalidParameter { field: format!("camera.{field}"), value, allowed: range.into() })
        };
        if self.plate >= super::photo::PLATES {
            return fail("plate", self.plate.to_string(), &format!("0–{}", super::photo::PLATES - 1));
        }
        if !in_range(self.kelvin, 1667.0, 25_000.0) {
            return fail("kelvin", self.kelvin.to_string(), "1667–25000");
        }
        if !in_range(self.exposure, 0.1, 4.0) {
            return fail("exposure", self.exposure.to_string(), "0.1–4");
        }
        if !in_range(self.drift, 0.0, 0.5) {
            return fail("drift", self.drift.to_string(), "0–0.5");
        }
        if !in_range(self.drift_period_frames, 1.0, 1e7) {
            return fail("drift_period_frames", self.drift_period_frames.to_string(), "1–1e7");
        }
        if !in_range(self.noise_sigma as f64, 0.0, 50.0) {
            return fail("noise_sigma", self.noise_sigma.to_string(), "0–50");
        }
        Ok(())
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub format: String,
    pub version: u32,
    pub name: String,
    pub seed: u64,
    pub frames: usize,
    pub fps: f64,
    /// `photo` when absent.
    #[serde(default)]
    pub style: Style,
    /// The photographic style's light and camera (defaults: as recorded).
    #[serde(default)]
    pub camera: Camera,
    pub cubes: Vec<Cube>,
    pub look: Look,
    pub gestures: Vec<Gesture>,
}

/// Where a gesture's hand is in one frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HandAt {
    /// Index into `Scenario::gestures`.
    pub gesture: usize,
    pub pose: HandPose,
    /// 0 → 1 on the way in, 1 while holding, 1 → 0 on the way out.
    pub progress: f64,
    /// The gesture's second hand, if it has one.
    pub other: Option<HandPose>,
}

fn smoothstep(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

fn lerp(a: Point, b: Point, t: f64) -> Point {
    a.plus(b.minus(a).scale(t))
}

/// Where a hand waits off the table, above the torso.
fn rest_tip(hold_tip: Point) -> Point {
    Point::new(hold_tip.x * 0.6 + 330.0 * 0.4, 150.0)
}

/// A scenario holds at most this many frames (a day at 100 fps is 8.6 million).
pub const MAX_FRAMES: usize = 10_000_000;
/// Coordinates in a scenario stay within ± this many pixels.
pub const MAX_COORD_PX: f64 = 100_000.0;

impl Look {
    /// Every number finite and in its range; the message names the field.
    pub fn validate(&self) -> Result<(), InvalidParameter> {
        let check = |ok: bool, field: &str, value: String, range: &str| {
            if ok {
                Ok(())
            } else {
                Err(InvalidParameter { field: format!("look.{field}"), value, allowed: range.into() })
            }
        };
        let in_range = |v: f64, lo: f64, hi: f64| v.is_finite() && (lo..=hi).contains(&v);
        check(in_range(self.hand_scale, 0.05, 10.0), "hand_scale", self.hand_scale.to_string(), "0.05–10")?;
        let g = self.light_gain;
        check(g.iter().all(|&v| in_range(v as f64, 0.0, 8.0)), "light_gain", format!("{g:?}"), "0–8 each")?;
        check(in_range(self.noise_sigma as f64, 0.0, 255.0), "noise_sigma", self.noise_sigma.to_string(), "0–255")?;
        check(in_range(self.tremor_px, 0.0, 100.0), "tremor_px", self.tremor_px.to_string(), "0–100")
    }
}

impl Scenario {
    /// Checks the version, every number, and that every gesture fits the recording.
    pub fn validate(&self) -> Result<(), ScenarioProblem> {
        if self.format != FORMAT {
            return Err(ScenarioProblem::Format);
        }
        if self.version != VERSION {
            return Err(ScenarioProblem::Version(self.version));
        }
        let number = |field: &str, value: String, allowed: String| InvalidParameter { field: field.into(), value, allowed };
        if self.frames == 0 || self.frames > MAX_FRAMES {
            return Err(number("frames", self.frames.to_string(), format!("1–{MAX_FRAMES}")).into());
        }
        if !(self.fps > 0.0 && self.fps <= 1000.0) {
            return Err(number("fps", self.fps.to_string(), "(0, 1000]".into()).into());
        }
        self.look.validate()?;
        self.camera.validate()?;
        for (i, c) in self.cubes.iter().enumerate() {
            let b = &c.bbox;
            let inside = |v: f64| v.is_finite() && v.abs() <= MAX_COORD_PX;
            if !([b.x1, b.y1, b.x2, b.y2].into_iter().all(inside) && b.x1 < b.x2 && b.y1 < b.y2) {
                let problem = format!("{:?} must be finite with x1 < x2 and y1 < y2 (|v| ≤ {MAX_COORD_PX})", [b.x1, b.y1, b.x2, b.y2]);
                return Err(ScenarioProblem::at(format!("cubes[{i}].box"), problem));
            }
        }
        for (i, g) in self.gestures.iter().enumerate() {
            let finite = |p: Point| p.x.is_finite() && p.y.is_finite() && p.x.abs() <= MAX_COORD_PX && p.y.abs() <= MAX_COORD_PX;
            if !finite(g.tip) || !finite(g.dir) || g.dir.norm() == 0.0 || g.other_tip.is_some_and(|p| !finite(p)) {
                let problem = format!("tip, other_tip and dir must be finite (|v| ≤ {MAX_COORD_PX}) and dir non-zero");
                return Err(ScenarioProblem::at(format!("gestures[{i}]"), problem));
            }
            if g.approach_frames > MAX_FRAMES || g.retract_frames > MAX_FRAMES {
                let problem = format!("approach_frames and retract_frames must be at most {MAX_FRAMES}");
                return Err(ScenarioProblem::at(format!("gestures[{i}]"), problem));
            }
            if g.hold[0] > g.hold[1] || g.hold[1] >= self.frames {
                let problem = format!("hold {:?} is not inside frames 0..{}", g.hold, self.frames);
                return Err(ScenarioProblem::at(format!("gesture {i}"), problem));
            }
            // One hand gestures at a time (the earlier would hide the later),
            // which also bounds the gestures by the frames.
            if let Some(prev) = i.checked_sub(1).map(|k| &self.gestures[k]) {
                if g.hold[0] <= prev.hold[1] {
                    let problem = format!("hold {:?} does not start after gesture {}'s hold {:?} ends", g.hold, i - 1, prev.hold);
                    return Err(ScenarioProblem::at(format!("gesture {i}"), problem));
                }
            }
            if g.kind == GestureKind::Point && !g.target.as_ref().is_some_and(|t| self.cubes.iter().any(|c| &c.color == t)) {
                let problem = format!("target {:?} is not one of the cubes", g.target);
                return Err(ScenarioProblem::at(format!("gesture {i}"), problem));
            }
        }
        Ok(())
    }

    /// Reads and checks a scenario file; the error names the file.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        let p = || path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Read { path: p(), source })?;
        let s: Scenario = serde_json::from_str(&text).map_err(|e| ScenarioError::Parse { path: p(), reason: e.to_string() })?;
        s.validate().map_err(|problem| ScenarioError::Invalid { path: p(), problem })?;
        Ok(s)
    }

    pub fn to_json_pretty(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|e| unreachable!("scenarios serialise: {e}"))
    }

    /// The scene at frame `n`.
    pub fn scene_at(&self, n: usize) -> Scene {
        let hand = self.hand_at(n);
        Scene {
            skin_rgb: self.look.skin_rgb,
            sleeve_rgb: self.look.sleeve_rgb,
            hand: hand.map(|h| h.pose),
            other_hands: hand.and_then(|h| h.other).into_iter().collect(),
            cubes: self.cubes.clone(),
            light_gain: self.look.light_gain,
            noise_sigma: self.look.noise_sigma,
            seed: self.seed.wrapping_mul(100_003).wrapping_add(n as u64),
        }
    }

    /// The hand at frame `n`: the first gesture under way.
    pub fn hand_at(&self, n: usize) -> Option<HandAt> {
        self.gestures.iter().enumerate().find_map(|(i, g)| {
            let (pose, progress) = self.pose(g, n)?;
            let other = g.other_tip.map(|o| {
                // The other arm: mirrored direction, the same way in and out.
                let rest = rest_tip(o);
                HandPose { tip: lerp(rest, o, progress), dir: Point::new(-g.dir.x, g.dir.y), ..pose }
            });
            Some(HandAt { gesture: i, pose, progress, other })
        })
    }

    /// The hand of gesture `g` at frame `n` and its progress, if `g` is under way.
    fn pose(&self, g: &Gesture, n: usize) -> Option<(HandPose, f64)> {
        let start = g.hold[0].saturating_sub(g.approach_frames);
        let end = g.hold[1] + g.retract_frames;
        if n < start || n > end {
            return None;
        }
        // 0 → 1 on the way in, 1 while holding, 1 → 0 on the way out.
        let t = if n < g.hold[0] {
            smoothstep((n - start) as f64 / g.approach_frames.max(1) as f64)
        } else if n > g.hold[1] {
            1.0 - smoothstep((n - g.hold[1]) as f64 / g.retract_frames.max(1) as f64)
        } else {
            1.0
        };
        let phase = n as f64 * 0.9 + self.seed as f64;
        let tremor = Point::new(phase.sin(), (phase * 1.3).cos()).scale(self.look.tremor_px * t);
        let mut tip = lerp(rest_tip(g.tip), g.tip, t).plus(tremor);
        let shape = match g.kind {
            GestureKind::Point | GestureKind::PointOutside if t > 0.6 => HandForm::Pointing,
            GestureKind::OpenHand | GestureKind::Wave => HandForm::Open,
            _ => HandForm::Fist,
        };
        if g.kind == GestureKind::Wave {
            tip.x += 60.0 * (n as f64 * 0.35).sin() * t;
        }
        Some((HandPose { tip, dir: g.dir, scale: self.look.hand_scale, shape }, t))
    }

    /// The frames in which a hand points at something (`Point` holds).
    pub fn pointing_intervals(&self) -> Vec<(String, usize, usize)> {
        self.gestures
            .iter()
            .filter(|g| g.kind == GestureKind::Point)
            .filter_map(|g| Some((g.target.clone()?, g.hold[0], g.hold[1])))
            .collect()
    }
}

/// A scenario file that cannot be rendered.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error("{path}: cannot read: {source}")]
    Read { path: String, source: std::io::Error },
    #[error("{path}: not a scenario: {reason}")]
    Parse { path: String, reason: String },
    #[error("{path}: {problem}")]
    Invalid { path: String, problem: ScenarioProblem },
}

/// What is wrong inside a scenario: its version, a number out of range
/// (the field named), or a cube or gesture that does not fit (the place named).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ScenarioProblem {
    #[error("\"format\" must be \"{FORMAT}\"")]
    Format,
    #[error("scenario version {0} is not supported (this deixis reads version {VERSION})")]
    Version(u32),
    #[error(transparent)]
    Number(#[from] InvalidParameter),
    /// `place` is e.g. `cubes[0].box` or `gesture 2`.
    #[error("{place}: {problem}")]
    At { place: String, problem: String },
}

impl ScenarioProblem {
    fn at(place: String, problem: String) -> Self {
        ScenarioProblem::At { place, problem }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::BoxPx;

    fn scenario() -> Scenario {
        Scenario {
            format: FORMAT.into(),
            version: VERSION,
            name: "t".into(),
            seed: 1,
            frames: 100,
            fps: 30.0,
            style: Style::Photo,
            camera: Camera::default(),
            cubes: vec![Cube { color: "red".into(), rgb: [200, 40, 30], bbox: BoxPx::new(300.0, 500.0, 390.0, 600.0) }],
            look: Look {
                skin_rgb: [220, 160, 130],
                sleeve_rgb: [70, 70, 80],
                hand_scale: 1.0,
                light_gain: [1.0; 3],
                noise_sigma: 2.0,
                tremor_px: 1.0,
            },
            gestures: vec![Gesture {
                kind: GestureKind::Point,
                target: Some("red".into()),
                hold: [40, 70],
                approach_frames: 20,
                retract_frames: 20,
                tip: Point::new(345.0, 450.0),
                dir: Point::new(0.0, 1.0),
                other_tip: None,
            }],
        }
    }

    #[test]
    fn hand_moves_in_holds_and_leaves() {
        let s = scenario();
        s.validate().unwrap();
        assert!(s.scene_at(10).hand.is_none());
        let hold = s.scene_at(55).hand.unwrap();
        assert!(hold.tip.dist(Point::new(345.0, 450.0)) <= 1.5 && hold.shape == HandForm::Pointing);
        let coming = s.scene_at(25).hand.unwrap();
        assert!(coming.tip.y < 400.0);
        assert!(s.scene_at(95).hand.is_none());
        assert_eq!(s.pointing_intervals(), vec![("red".to_string(), 40, 70)]);
        let json = s.to_json_pretty();
        assert_eq!(serde_json::from_str::<Scenario>(&json).unwrap(), s);
        assert!(json.len() < 2000, "scenarios are small: {} bytes", json.len());
        // A version-1 file from before the photographic style reads as photo
        // with the recorded light.
        let mut old: serde_json::Value = serde_json::from_str(&json).unwrap();
        let fields = old.as_object_mut().unwrap();
        assert!(fields.remove("style").is_some() && fields.remove("camera").is_some());
        let back: Scenario = serde_json::from_value(old).unwrap();
        assert_eq!((back.style, back.camera), (Style::Photo, Camera::default()));
    }

    #[test]
    fn bad_scenarios_are_named() {
        let mut s = scenario();
        s.gestures[0].hold = [40, 120];
        assert!(s.validate().unwrap_err().to_string().contains("gesture 0"));
        let mut s = scenario();
        s.gestures[0].target = Some("blue".into());
        assert!(s.validate().unwrap_err().to_string().contains("blue"));
    }

    #[test]
    fn hostile_numbers_are_errors_naming_the_field() {
        type Edit = Box<dyn Fn(&mut Scenario)>;
        let cases: Vec<(Edit, &str)> = vec![
            (Box::new(|s| s.look.light_gain = [3e38, 3e38, 3e38]), "look.light_gain"),
            (Box::new(|s| s.look.light_gain[1] = f32::NAN), "look.light_gain"),
            (Box::new(|s| s.look.hand_scale = -1.0), "look.hand_scale"),
            (Box::new(|s| s.look.noise_sigma = f32::INFINITY), "look.noise_sigma"),
            (Box::new(|s| s.look.tremor_px = f64::NAN), "look.tremor_px"),
            (Box::new(|s| s.cubes[0].bbox.x2 = s.cubes[0].bbox.x1 - 5.0), "cubes[0].box"),
            (Box::new(|s| s.cubes[0].bbox.y1 = f64::NAN), "cubes[0].box"),
            (Box::new(|s| s.gestures[0].dir = Point::new(0.0, 0.0)), "gestures[0]"),
            (Box::new(|s| s.gestures[0].tip.x = 1e300), "gestures[0]"),
            (Box::new(|s| s.frames = 0), "frames"),
            (Box::new(|s| s.frames = MAX_FRAMES + 1), "frames"),
            (Box::new(|s| s.camera.plate = 12), "camera.plate"),
            (Box::new(|s| s.camera.kelvin = f64::NAN), "camera.kelvin"),
            (Box::new(|s| s.camera.kelvin = 100.0), "camera.kelvin"),
            (Box::new(|s| s.camera.exposure = 1e9), "camera.exposure"),
            (Box::new(|s| s.camera.drift = 0.9), "camera.drift"),
            (Box::new(|s| s.camera.drift_period_frames = 0.0), "camera.drift_period_frames"),
            (Box::new(|s| s.camera.noise_sigma = f32::NAN), "camera.noise_sigma"),
            // Thousands of copies of one gesture (found by the fuzzer: > 10 s to prepare).
            (Box::new(|s| s.gestures = vec![s.gestures[0].clone(); 3000]), "gesture 1"),
        ];
        for (edit, field) in cases {
            let mut s = scenario();
            edit(&mut s);
            let e = s.validate().unwrap_err();
            let named = match &e {
                ScenarioProblem::Number(p) => p.field == field,
                ScenarioProblem::At { place, .. } => place.starts_with(field),
                _ => false,
            };
            assert!(named, "{field}: {e}");
        }
    }
}
