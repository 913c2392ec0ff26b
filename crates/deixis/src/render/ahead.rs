//! Analysis one step ahead of drawing: frames are analysed on a thread of
//! their own while the caller draws and encodes the previous ones, so a
//! render uses both cores of a two-core machine.

use std::sync::mpsc::sync_channel;
use std::sync::Arc;

use image::RgbImage;

/// Frames analysed ahead at most (bounds memory).
const AHEAD: usize = 3;

/// Calls `analyse` on every frame of `frames` in order on a background
/// thread and `consume` on the results in the same order on this one. The
/// first error (of a frame or of `consume`) stops both.
pub fn with_analysis_ahead<A, E>(
    frames: impl Iterator<Item = (usize, Result<Arc<RgbImage>, E>)> + Send,
    mut analyse: impl FnMut(usize, &RgbImage) -> A + Send,
    mut consume: impl FnMut(usize, &RgbImage, A) -> Result<(), E>,
) -> Result<(), E>
where
    A: Send,
    E: Send,
{
    let (tx, rx) = sync_channel(AHEAD);
    std::thread::scope(|s| {
        s.spawn(move || {
            for (n, frame) in frames {
                let item = frame.map(|img| {
                    let a = analyse(n, &img);
                    (img, a)
                });
                let failed = item.is_err();
                // The receiver is gone when `consume` failed: stop.
                if tx.send((n, item)).is_err() || failed {
                    return;
                }
            }
        });
        for (n, item) in rx {
            let (img, a) = item?;
            consume(n, &img, a)?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_come_in_order_and_the_first_error_stops() {
        let img = Arc::new(RgbImage::new(2, 2));
        let frames = (0..50).map(|n| (n, Ok::<_, String>(img.clone())));
        let mut seen = Vec::new();
        with_analysis_ahead(
            frames,
            |n, _| n * 2,
            |n, _, a| {
                seen.push((n, a));
                Ok(())
            },
        )
        .unwrap();
        assert_eq!(seen, (0..50).map(|n| (n, n * 2)).collect::<Vec<_>>());

        let frames = (0..50).map(|n| (n, if n == 7 { Err(format!("frame {n} is damaged")) } else { Ok(img.clone()) }));
        let mut count = 0;
        let e = with_analysis_ahead(
            frames,
            |_, _| (),
            |_, _, _| {
                count += 1;
                Ok(())
            },
        );
        assert_eq!((e, count), (Err("frame 7 is damaged".to_string()), 7));
        let e = with_analysis_ahead((0..50).map(|n| (n, Ok(img.clone()))), |_, _| (), |n, _, _| if n == 3 { Err(n) } else { Ok(()) });
        assert_eq!(e, Err(3));
    }
}
