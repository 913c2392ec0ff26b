//! Playback logic: which frame to ask for next, every frame in turn or at
//! the recording's rate.

use std::time::Instant;

use crate::state::settings::PlayMode;

#[derive(Clone, Debug, Default)]
pub struct Playback {
    pub playing: bool,
    /// When real-time playback started, and from which frame.
    clock: Option<(Instant, usize)>,
    /// Play was pressed on the last frame: start over from the first.
    restart: bool,
}

impl Playback {
    pub fn toggle(&mut self, at_frame: usize, frames: usize) {
        self.playing = !self.playing;
        // Playing from the last frame starts over.
        self.restart = self.playing && at_frame + 1 >= frames;
        self.clock = self.playing.then(|| (Instant::now(), at_frame));
    }

    pub fn stop(&mut self) {
        self.playing = false;
        self.clock = None;
    }

    /// The frame to request now, if it differs from `requested`.
    /// `shown_fresh`: the requested frame is on screen.
    pub fn advance(&mut self, mode: PlayMode, now: Instant, fps: f64, requested: usize, shown_fresh: bool, frames: usize) -> Option<usize> {
        if !self.playing || frames == 0 {
            return None;
        }
        if self.restart {
            self.restart = false;
            self.clock = Some((now, 0));
            return Some(0);
        }
        let next = match mode {
            PlayMode::EveryFrame => {
                if !shown_fresh {
                    return None;
                }
                requested + 1
            }
            PlayMode::RealTime => {
                let (t0, start) = *self.clock.get_or_insert((now, requested));
                start + (now.saturating_duration_since(t0).as_secs_f64() * fps.max(1.0)) as usize
            }
        };
        if next >= frames {
            self.stop();
            return (requested + 1 < frames).then_some(frames - 1);
        }
        (next != requested).then_some(next)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn every_frame_waits_for_the_shown_frame_and_stops_at_the_end() {
        let mut p = Playback::default();
        p.toggle(3, 5);
        let now = Instant::now();
        assert_eq!(p.advance(PlayMode::EveryFrame, now, 30.0, 3, false, 5), None, "waits for frame 3");
        assert_eq!(p.advance(PlayMode::EveryFrame, now, 30.0, 3, true, 5), Some(4));
        assert_eq!(p.advance(PlayMode::EveryFrame, now, 30.0, 4, true, 5), None);
        assert!(!p.playing, "stops on the last frame");
    }

    #[test]
    fn real_time_skips_frames_to_keep_the_clock() {
        let mut p = Playback::default();
        p.toggle(10, 1000);
        let t0 = Instant::now();
        assert_eq!(p.advance(PlayMode::RealTime, t0, 30.0, 10, true, 1000), None);
        let later = t0 + Duration::from_millis(1000);
        assert_eq!(p.advance(PlayMode::RealTime, later, 30.0, 10, false, 1000), Some(40));
    }

    #[test]
    fn playing_from_the_last_frame_starts_over() {
        let mut p = Playback::default();
        p.toggle(4, 5);
        assert_eq!(p.advance(PlayMode::EveryFrame, Instant::now(), 30.0, 4, true, 5), Some(0));
        assert_eq!(p.advance(PlayMode::EveryFrame, Instant::now(), 30.0, 0, true, 5), Some(1));
        let mut q = Playback::default();
        q.toggle(0, 2);
        assert_eq!(q.advance(PlayMode::EveryFrame, Instant::now(), 30.0, 0, true, 2), Some(1));
        assert_eq!(q.advance(PlayMode::EveryFrame, Instant::now(), 30.0, 1, true, 2), None, "stops, no loop");
        assert!(!q.playing);
    }
}
