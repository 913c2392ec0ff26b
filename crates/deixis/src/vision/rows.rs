//! Row loops of the whole-frame passes, on rayon's pool when it has more
//! than one thread.

use rayon::prelude::*;

/// Calls `f(out_row, src_row)` for each pair of `out.chunks_exact_mut(out_len)`
/// and `src.chunks_exact(src_len)` (up to the shorter), in batches of at
/// least `min_rows` rows on rayon's pool. When the pool has one thread
/// (one core, or `RAYON_NUM_THREADS=1`) the calling thread runs the rows
/// itself: handing them to the pool's only worker and waiting for it cost
/// two thread switches per call, ~25 µs a frame on one core (two passes).
pub fn zip_rows<A: Send, B: Sync>(
    out: &mut [A],
    out_len: usize,
    src: &[B],
    src_len: usize,
    min_rows: usize,
    f: impl Fn(&mut [A], &[B]) + Sync + Send,
) {
    if out_len == 0 || src_len == 0 {
        return;
    }
    if rayon::current_num_threads() <= 1 {
        out.chunks_exact_mut(out_len).zip(src.chunks_exact(src_len)).for_each(|(o, s)| f(o, s));
    } else {
        out.par_chunks_exact_mut(out_len).zip(src.par_chunks_exact(src_len)).with_min_len(min_rows.max(1)).for_each(|(o, s)| f(o, s));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each output row gets the sum of its source row, on one thread and on two.
    #[test]
    fn every_row_pair_is_visited_once_on_any_pool() {
        let src: Vec<u32> = (0..7 * 5).collect();
        let expected: Vec<u32> = src.chunks_exact(5).flat_map(|r| [r.iter().sum(), r[0]]).collect();
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("a pool");
            let mut out = vec![0u32; 7 * 2];
            pool.install(|| zip_rows(&mut out, 2, &src, 5, 2, |o, s| o.copy_from_slice(&[s.iter().sum(), s[0]])));
            assert_eq!(out, expected, "{threads} thread(s)");
        }
    }

    #[test]
    fn rows_stop_at_the_shorter_side_and_empty_rows_do_nothing() {
        let mut out = vec![0u8; 4];
        zip_rows(&mut out, 1, &[1u8, 2], 1, 1, |o, s| o[0] = s[0]);
        assert_eq!(out, [1, 2, 0, 0]);
        zip_rows(&mut out, 0, &[9u8], 1, 1, |o, s| o[0] = s[0]);
        assert_eq!(out, [1, 2, 0, 0]);
    }
}
