//! The re-enactment: a scenario and its annotation per configuration, from
//! the paper's rules or from the authors' table, plus edge-case and noise
//! recordings without a target.

use super::gesture::{Camera, Gesture, GestureKind, Look, Scenario, Style, FORMAT, VERSION};
use super::layout::{paper_layouts, Layout};
use super::scene::Cube;
use crate::annotation::{AmbiguityClass, AnnotatedObject, AnnotationDoc, Interval, RecordingKind};
use crate::geometry::{BoxPx, Point};
use crate::rng::Rng;
use crate::vision::skin::{SKIN_CHROMA_COV, SKIN_CHROMA_MEAN};

pub const FPS: f64 = 30.0;

/// The cube colours as the real cubes look under the scene's light.
pub fn cube_rgb(color: &str) -> [u8; 3] {
    match color {
        "red" => [205, 62, 40],
        "yellow" => [238, 200, 35],
        "green" => [70, 165, 55],
        _ => [128, 128, 128],
    }
}

/// A skin tone drawn from the Gaussian fitted to the authors' skin pixels.
fn skin_tone(rng: &mut Rng) -> [u8; 3] {
    let [[a, b], [_, d]] = SKIN_CHROMA_COV;
    // Cholesky of the 2×2 covariance, then shrink to stay in the core.
    let l11 = a.sqrt();
    let l21 = b / l11;
    let l22 = (d - l21 * l21).max(0.0).sqrt();
    let (z1, z2) = (rng.normal().clamp(-1.5, 1.5), rng.normal().clamp(-1.5, 1.5));
    let cb = SKIN_CHROMA_MEAN[0] + 0.8 * l11 * z1;
    let cr = SKIN_CHROMA_MEAN[1] + 0.8 * (l21 * z1 + l22 * z2);
    let y = rng.range(165.0, 200.0);
    let rgb = [y + 1.403 * (cr - 128.0), y - 0.344 * (cb - 128.0) - 0.714 * (cr - 128.0), y + 1.773 * (cb - 128.0)];
    rgb.map(|v| v.clamp(0.0, 255.0) as u8)
}

/// The person and light of one recording; a4 recordings get the yellow cast
/// the paper reports more often.
fn look(rng: &mut Rng, class: AmbiguityClass) -> Look {
    let cast_share = if class == AmbiguityClass::A4 { 0.35 } else { 0.1 };
    let light_gain = if rng.uniform() < cast_share { [1.04, 1.0, 0.8] } else { [1.0, 1.0, 1.0] };
    let shade = rng.range(45.0, 90.0) as u8;
    Look {
        skin_rgb: skin_tone(rng),
        sleeve_rgb: [shade, shade, shade.saturating_add(8)],
        hand_scale: rng.range(0.92, 1.08),
        light_gain,
        noise_sigma: rng.range(1.5, 3.0) as f32,
        tremor_px: rng.range(0.5, 2.0),
    }
}

/// The camera is drawn from its own stream, so that adding it left every
/// other draw of a recording (layout, timing, look) as it was.
const CAMERA_STREAM: u64 = 0x00CA_3E0A;

/// The light and camera of one photographic recording.
///
/// - plate: one of the real frames' scenes, person and hand;
/// - exposure: around the set's mean, with the spread measured between the
///   real frames (`photo.json`), and drifting by as much over a few seconds;
/// - cast: along the colour-temperature locus; mostly near the recorded
///   balance, sometimes warm (3000–4200 K, skin turning orange-yellow),
///   more often in a4 recordings, where the paper reports the yellow cast.
fn camera(rng: &mut Rng, class: AmbiguityClass) -> Camera {
    let (exposure_sd, noise) = super::photo::assets::bundled_measurements();
    let cast_share = if class == AmbiguityClass::A4 { 0.35 } else { 0.1 };
    let kelvin = if rng.uniform() < cast_share { rng.range(3000.0, 4200.0) } else { rng.range(5600.0, 7600.0) };
    Camera {
        plate: rng.below(super::photo::PLATES),
        kelvin: kelvin.round(),
        exposure: (1.0 + exposure_sd * rng.normal().clamp(-2.0, 2.0) * 1.0).clamp(0.5, 1.5),
        drift: exposure_sd,
        drift_period_frames: rng.range(150.0, 450.0).round(),
        noise_sigma: (noise * 0.5) as f32,
        motion_blur: true,
    }
}

/// Where the fingertip holds when pointing at `b`: above it, aimed near its
/// centre with the imprecision of a person pointing (a few pixels off the
/// centre and a few degrees off the line).
fn aim(rng: &mut Rng, b: &BoxPx) -> (Point, Point) {
    let c = b.center().plus(Point::new(0.12 * b.width() * rng.normal(), 0.0));
    let tip = Point::new(c.x + 6.0 * rng.normal(), b.y1 - rng.range(35.0, 70.0));
    let to = c.minus(tip);
    let jitter = (4.0 * rng.normal()).to_radians();
    let dir = Point::new(to.x * jitter.cos() - to.y * jitter.sin(), to.x * jitter.sin() + to.y * jitter.cos());
    (tip, dir.scale(1.0 / dir.norm()))
}

fn cubes_of(objects: &[(String, BoxPx)]) -> Vec<Cube> {
    objects.iter().map(|(c, b)| Cube { color: c.clone(), rgb: cube_rgb(c), bbox: *b }).collect()
}

/// A scenario that points at each `(colour, first, last)` in turn.
pub fn pointing_scenario(
    name: &str,
    seed: u64,
    class: AmbiguityClass,
    objects: &[(String, BoxPx)],
    intervals: &[(String, usize, usize)],
) -> Scenario {
    let mut rng = Rng::new(seed);
    let look = look(&mut rng, class);
    let camera = camera(&mut Rng::new(seed ^ CAMERA_STREAM), class);
    let mut prev_end = 0usize;
    let gestures = intervals
        .iter()
        .filter_map(|(color, first, last)| {
            let b = objects.iter().find(|(c, _)| c == color)?.1;
            let (tip, dir) = aim(&mut rng, &b);
            let approach = 20.min(first.saturating_sub(prev_end) / 2).max(1);
            prev_end = *last;
            Some(Gesture {
                other_tip: None,
                kind: GestureKind::Point,
                target: Some(color.clone()),
                hold: [*first, *last],
                approach_frames: approach,
                retract_frames: 15,
                tip,
                dir,
            })
        })
        .collect::<Vec<_>>();
    let frames = intervals.iter().map(|i| i.2).max().unwrap_or(60) + 40;
    // Retracting must end before the next approach starts.
    let mut gestures = gestures;
    for i in 0..gestures.len().saturating_sub(1) {
        let room = gestures[i + 1].hold[0].saturating_sub(gestures[i + 1].approach_frames).saturating_sub(gestures[i].hold[1] + 1);
        gestures[i].retract_frames = gestures[i].retract_frames.min(room);
    }
    Scenario {
        format: FORMAT.into(),
        version: VERSION,
        name: name.into(),
        seed,
        frames,
        fps: FPS,
        style: Style::Photo,
        camera,
        cubes: cubes_of(objects),
        look,
        gestures,
    }
}

/// The annotation a scenario implies.
pub fn annotation_for(s: &Scenario, class: AmbiguityClass, kind: RecordingKind) -> AnnotationDoc {
    let mut d = AnnotationDoc::new(&s.name, [super::scene::FRAME_WIDTH, super::scene::FRAME_HEIGHT]);
    d.ambiguity_class = class;
    d.class_overridden = crate::annotation::naming::parse_name(&s.name).0 != Some(class);
    d.kind = kind;
    d.frames = Some(s.frames);
    d.objects = s.cubes.iter().map(|c| AnnotatedObject { color: c.color.clone(), bbox: c.bbox }).collect();
    d.intervals = s.pointing_intervals().into_iter().map(|(object, first, last)| Interval { object, first, last }).collect();
    d
}

/// Pointing intervals by the paper's timing: the first pointing starts
/// after 50–90 frames, holds 30–50, the next follows 30–60 frames later.
fn paper_timing(rng: &mut Rng, colors: &[String]) -> Vec<(String, usize, usize)> {
    let mut t = rng.range(50.0, 90.0) as usize;
    colors
        .iter()
        .map(|c| {
            let hold = rng.range(30.0, 50.0) as usize;
            let iv = (c.clone(), t, t + hold);
            t += hold + rng.range(30.0, 60.0) as usize;
            iv
        })
        .collect()
}

/// One recording: scenario and annotation.
pub struct Recorded {
    pub scenario: Scenario,
    pub annotation: AnnotationDoc,
}

/// The default re-enactment: the 95 configurations by the paper's rules.
pub fn paper_dataset(seed: u64) -> Vec<Recorded> {
    paper_layouts().into_iter().enumerate().map(|(i, l)| from_layout(&l, seed.wrapping_add(i as u64 * 7919))).collect()
}

/// The built-in sample (the viewer's, the benches'): the first re-enacted
/// a4 configuration with three cubes under the recorded light.
pub fn sample() -> Recorded {
    let mut all = paper_dataset(1);
    let i = all
        .iter()
        .position(|r| {
            r.annotation.ambiguity_class == crate::annotation::doc::AmbiguityClass::A4
                && r.annotation.objects.len() == 3
                && (5600.0..=7600.0).contains(&r.scenario.camera.kelvin)
        })
        .unwrap_or(0);
    all.swap_remove(i)
}

fn from_layout(l: &Layout, seed: u64) -> Recorded {
    let mut rng = Rng::new(seed ^ 0xA5A5);
    let colors: Vec<String> = l.cubes.iter().map(|c| c.0.clone()).collect();
    let intervals = paper_timing(&mut rng, &colors);
    let scenario = pointing_scenario(&l.name, seed, l.class, &l.cubes, &intervals);
    let annotation = annotation_for(&scenario, l.class, RecordingKind::Configuration);
    Recorded { scenario, annotation }
}

/// The authors' exact boxes and intervals, one recording per table row.
pub fn csv_dataset(docs: &[AnnotationDoc], seed: u64) -> Vec<Recorded> {
    docs.iter()
        .enumerate()
        .map(|(i, d)| {
            let objects: Vec<(String, BoxPx)> = d.objects.iter().map(|o| (o.color.clone(), o.bbox)).collect();
            let mut intervals: Vec<(String, usize, usize)> = d.intervals.iter().map(|iv| (iv.object.clone(), iv.first, iv.last)).collect();
            intervals.sort_by_key(|iv| iv.1);
            let scenario = pointing_scenario(&d.configuration, seed.wrapping_add(i as u64 * 7919), d.ambiguity_class, &objects, &intervals);
            let mut annotation = annotation_for(&scenario, d.ambiguity_class, RecordingKind::Configuration);
            annotation.source_row = d.source_row;
            annotation.frame_size = d.frame_size;
            Recorded { scenario, annotation }
        })
        .collect()
}

/// 23 recordings without a target, as the paper's edge cases: pointing
/// outside the table, hands resting, open hands, fists, waving.
pub fn edge_cases(seed: u64) -> Vec<Recorded> {
    let kinds = [
        (GestureKind::PointOutside, RecordingKind::EdgeCase, "point_outside", 5),
        (GestureKind::Rest, RecordingKind::EdgeCase, "hand_resting", 4),
        (GestureKind::OpenHand, RecordingKind::Noise, "open_hand", 5),
        (GestureKind::Fist, RecordingKind::Noise, "fist", 4),
        (GestureKind::Wave, RecordingKind::Noise, "waving", 5),
    ];
    let layouts = paper_layouts();
    let mut out = Vec::new();
    for (kind, rec_kind, label, count) in kinds {
        for k in 0..count {
            let s = seed.wrapping_add(out.len() as u64 * 104_729 + 17);
            let mut rng = Rng::new(s);
            let l = &layouts[rng.below(layouts.len())];
            let (mut tip, dir) = match kind {
                // Beside the table or up at the curtain: no cube in the way.
                GestureKind::PointOutside => {
                    let left = k % 2 == 0;
                    (Point::new(if left { 25.0 } else { 675.0 }, rng.range(330.0, 420.0)), Point::new(if left { -0.5 } else { 0.5 }, 0.85))
                }
                GestureKind::Rest => (Point::new(rng.range(150.0, 550.0), rng.range(360.0, 420.0)), Point::new(0.2, 1.0)),
                _ => (Point::new(rng.range(180.0, 520.0), rng.range(380.0, 450.0)), Point::new(0.0, 1.0)),
            };
            tip.y = tip.y.min(470.0);
            let first = rng.range(40.0, 70.0) as usize;
            let hold = [first, first + rng.range(40.0, 70.0) as usize];
            // Every second open-hand recording holds up both hands (the
            // real-footage failure: two open hands taken for pointing); the
            // other hand mirrored across the table, from its own stream.
            let other_tip = (kind == GestureKind::OpenHand && k % 2 == 1).then(|| {
                let mut o = Rng::new(s ^ 0x0007_0BA2);
                Point::new((700.0 - tip.x + o.range(-40.0, 40.0)).clamp(60.0, 640.0), tip.y + o.range(-30.0, 30.0))
            });
            let gesture = Gesture {
                kind,
                target: None,
                hold,
                approach_frames: 20,
                retract_frames: 15,
                tip,
                dir: dir.scale(1.0 / dir.norm()),
                other_tip,
            };
            let name = format!("edge_{label}_{}", k + 1);
            let scenario = Scenario {
                format: FORMAT.into(),
                version: VERSION,
                name: name.clone(),
                seed: s,
                frames: hold[1] + 40,
                fps: FPS,
                style: Style::Photo,
                camera: camera(&mut Rng::new(s ^ CAMERA_STREAM), AmbiguityClass::None),
                cubes: cubes_of(&l.cubes),
                look: look(&mut rng, AmbiguityClass::None),
                gestures: vec![gesture],
            };
            let annotation = annotation_for(&scenario, AmbiguityClass::None, rec_kind);
            out.push(Recorded { scenario, annotation });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_dataset_is_valid_and_seeded() {
        let a = paper_dataset(1);
        assert_eq!(a.len(), 95);
        for r in &a {
            r.scenario.validate().unwrap_or_else(|e| panic!("{}: {e}", r.scenario.name));
            r.annotation.validate(&crate::annotation::doc::KNOWN_COLORS).unwrap_or_else(|e| panic!("{}: {e}", r.scenario.name));
            assert_eq!(r.annotation.intervals.len(), r.scenario.cubes.len());
        }
        assert_eq!(paper_dataset(1)[40].scenario, a[40].scenario);
        assert_ne!(paper_dataset(2)[40].scenario, a[40].scenario);
        let e = edge_cases(1);
        assert_eq!(e.len(), 23);
        assert!(e.iter().all(|r| r.annotation.intervals.is_empty() && r.scenario.validate().is_ok()));
    }
}
