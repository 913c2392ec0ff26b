//! What a live source is: the text the user gave and the ffmpeg input
//! arguments it stands for.

use super::LiveError;

/// A live source as given on the command line (`--live SPEC`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LiveSpec {
    /// The text given, for messages and titles.
    pub text: String,
    /// The ffmpeg arguments that open it (ending in `-i …`).
    pub input_args: Vec<String>,
}

/// URL schemes handed to ffmpeg as they are.
const URL_SCHEMES: [&str; 9] = ["rtsp", "rtsps", "rtmp", "udp", "rtp", "tcp", "srt", "http", "https"];

impl LiveSpec {
    /// Reads a spec:
    /// - `/dev/videoN`: a V4L2 camera (`-f v4l2 -i /dev/videoN`);
    /// - `rtsp://`, `udp://`, `http://` and other stream URLs, as given;
    /// - `lavfi:GRAPH`: an ffmpeg filter graph (`-re -f lavfi -i GRAPH`),
    ///   e.g. `lavfi:testsrc2=size=700x950:rate=30`, delivered at its own
    ///   frame rate (`-re`) as a camera would deliver it;
    /// - text starting with `-`: raw ffmpeg input arguments, split like a
    ///   shell does (quotes group words), e.g. `-re -i clip.mp4`.
    pub fn parse(text: &str) -> Result<LiveSpec, LiveError> {
        let t = text.trim();
        let fail = |reason: &str| LiveError::NotASource { spec: text.to_string(), reason: reason.to_string() };
        let input_args: Vec<String> = if t.starts_with("/dev/video") {
            vec!["-f".into(), "v4l2".into(), "-i".into(), t.into()]
        } else if let Some(graph) = t.strip_prefix("lavfi:") {
            if graph.trim().is_empty() {
                return Err(fail("lavfi: needs a filter graph, e.g. lavfi:testsrc2=size=700x950:rate=30"));
            }
            vec!["-re".into(), "-f".into(), "lavfi".into(), "-i".into(), graph.trim().into()]
        } else if t.starts_with('-') {
            let words = split_words(t).map_err(|r| fail(&r))?;
            if !words.iter().any(|w| w == "-i") {
                return Err(fail("raw ffmpeg input arguments need an -i INPUT"));
            }
            words
        } else if t.split_once("://").is_some_and(|(s, _)| URL_SCHEMES.contains(&s.to_ascii_lowercase().as_str())) {
            vec!["-i".into(), t.into()]
        } else {
            return Err(fail(
                "not a live source: give /dev/videoN, a stream URL (rtsp://, udp://, http://…), lavfi:GRAPH, or raw ffmpeg input arguments starting with -",
            ));
        };
        Ok(LiveSpec { text: t.to_string(), input_args })
    }
}

/// Splits `s` on whitespace; single and double quotes group words.
fn split_words(s: &str) -> Result<Vec<String>, String> {
    let mut words = Vec::new();
    let mut word: Option<String> = None;
    let mut quote: Option<char> = None;
    for c in s.chars() {
        match (quote, c) {
            (Some(q), c) if c == q => quote = None,
            (Some(_), c) => word.get_or_insert_with(String::new).push(c),
            (None, '\'' | '"') => {
                quote = Some(c);
                word.get_or_insert_with(String::new);
            }
            (None, c) if c.is_whitespace() => words.extend(word.take()),
            (None, c) => word.get_or_insert_with(String::new).push(c),
        }
    }
    if let Some(q) = quote {
        return Err(format!("the quote {q} is never closed"));
    }
    words.extend(word);
    Ok(words)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(s: &str) -> Vec<String> {
        LiveSpec::parse(s).unwrap().input_args
    }

    #[test]
    fn each_kind_of_source_becomes_its_ffmpeg_input() {
        assert_eq!(args("/dev/video0"), ["-f", "v4l2", "-i", "/dev/video0"]);
        assert_eq!(args("udp://127.0.0.1:5000"), ["-i", "udp://127.0.0.1:5000"]);
        assert_eq!(args("RTSP://cam/stream"), ["-i", "RTSP://cam/stream"]);
        assert_eq!(args("lavfi:testsrc2=size=64x48:rate=30"), ["-re", "-f", "lavfi", "-i", "testsrc2=size=64x48:rate=30"]);
        assert_eq!(args(r#"-re -i "my clip.mp4""#), ["-re", "-i", "my clip.mp4"]);
        assert_eq!(args("-f x11grab -i ''"), ["-f", "x11grab", "-i", ""]);
    }

    #[test]
    fn what_is_no_source_says_so() {
        for (s, says) in [
            ("clip.mp4", "not a live source"),
            ("lavfi:", "needs a filter graph"),
            ("-re clip.mp4", "need an -i INPUT"),
            ("-i 'clip.mp4", "never closed"),
            ("ftp://x/y", "not a live source"),
        ] {
            let e = LiveSpec::parse(s).unwrap_err().to_string();
            assert!(e.contains(says) && e.contains(s.trim()), "{s}: {e}");
        }
    }
}
