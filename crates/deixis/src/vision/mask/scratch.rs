//! Word buffers that the mask passes reuse (morphology, the objects'
//! re-check on other CPUs than AVX-512 VBMI), one small pool per thread.
//!
//! The passes write every word of a buffer before they read it, so a
//! buffer is handed out as it was left, not zeroed: a frame's morphology
//! zeroed ~2 MB of temporaries, ~6 % of the pipeline on one core. Unit
//! tests hand out poisoned words instead, so a pass that read a word it had
//! not written would fail its tests.

use std::cell::RefCell;
use std::ops::{Deref, DerefMut};

/// Buffers kept per thread (a morphology call holds at most four at once).
const KEPT: usize = 6;

thread_local! {
    static POOL: RefCell<Vec<Vec<u64>>> = const { RefCell::new(Vec::new()) };
}

/// `len` words of unspecified content, back to the pool when dropped.
pub(crate) struct Words {
    buf: Vec<u64>,
    len: usize,
}

/// A buffer of `len` words whose content the caller must write before reading.
pub(crate) fn words(len: usize) -> Words {
    let mut buf = POOL.try_with(|p| p.borrow_mut().pop()).ok().flatten().unwrap_or_default();
    if buf.len() < len {
        buf.resize(len, 0);
    }
    #[cfg(test)]
    buf[..len].fill(0xA5A5_A5A5_A5A5_A5A5);
    Words { buf, len }
}

impl Deref for Words {
    type Target = [u64];
    fn deref(&self) -> &[u64] {
        &self.buf[..self.len]
    }
}

impl DerefMut for Words {
    fn deref_mut(&mut self) -> &mut [u64] {
        &mut self.buf[..self.len]
    }
}

impl Drop for Words {
    fn drop(&mut self) {
        let buf = std::mem::take(&mut self.buf);
        // During thread teardown the pool may be gone: the buffer is freed.
        let _ = POOL.try_with(|p| {
            let mut p = p.borrow_mut();
            if p.len() < KEPT {
                p.push(buf);
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buffers_have_their_length_and_are_reused() {
        let a = words(100);
        assert_eq!(a.len(), 100);
        let ptr = a.as_ptr();
        drop(a);
        let b = words(40);
        assert_eq!((b.len(), b.as_ptr()), (40, ptr), "the dropped buffer comes back");
        let c = words(300);
        assert_eq!(c.len(), 300);
        assert!(c.iter().all(|&w| w == 0xA5A5_A5A5_A5A5_A5A5), "tests see poison, not zeros");
    }
}
