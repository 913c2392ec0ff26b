//! A small least-recently-used frame cache shared between threads.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex};

use image::RgbImage;

/// Holds at most `capacity` decoded frames; the least recently used goes.
#[derive(Debug)]
pub struct FrameCache {
    capacity: usize,
    entries: Mutex<VecDeque<(usize, Arc<RgbImage>)>>,
}

impl FrameCache {
    pub fn new(capacity: usize) -> Self {
        Self { capacity: capacity.max(1), entries: Mutex::new(VecDeque::new()) }
    }

    pub fn get(&self, n: usize) -> Option<Arc<RgbImage>> {
        let mut e = self.entries.lock().unwrap_or_else(|p| p.into_inner());
        let i = e.iter().position(|(k, _)| *k == n)?;
        let hit = e.remove(i)?;
        let img = hit.1.clone();
        e.push_front(hit);
        Some(img)
    }

    pub fn put(&self, n: usize, img: Arc<RgbImage>) {
        let mut e = self.entries.lock().unwrap_or_else(|p| p.into_inner());
        e.retain(|(k, _)| *k != n);
        e.push_front((n, img));
        e.truncate(self.capacity);
    }

    pub fn len(&self) -> usize {
        self.entries.lock().map(|e| e.len()).unwrap_or(0)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn evicts_least_recently_used() {
        let c = FrameCache::new(2);
        let img = Arc::new(RgbImage::new(1, 1));
        c.put(1, img.clone());
        c.put(2, img.clone());
        assert!(c.get(1).is_some());
        c.put(3, img);
        assert!(c.get(2).is_none() && c.get(1).is_some() && c.get(3).is_some());
        assert_eq!(c.len(), 2);
    }
}
