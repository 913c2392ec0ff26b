//! Splitting interleaved RGB into planes, 64 pixels at a time, so the
//! per-pixel arithmetic of the colour passes runs on vector lanes.

/// Pixels per block: one word of a bit mask.
pub const BLOCK: usize = 64;

/// One block as three planes.
#[derive(Clone)]
pub struct Planes {
    pub r: [u8; BLOCK],
    pub g: [u8; BLOCK],
    pub b: [u8; BLOCK],
}

impl Default for Planes {
    fn default() -> Self {
        Self { r: [0; BLOCK], g: [0; BLOCK], b: [0; BLOCK] }
    }
}

/// Splits up to 64 RGB pixels (`px.len() / 3`); returns how many.
#[inline(always)]
pub fn deinterleave_scalar(px: &[u8], p: &mut Planes) -> usize {
    let n = (px.len() / 3).min(BLOCK);
    for (k, c) in px.chunks_exact(3).take(n).enumerate() {
        p.r[k] = c[0];
        p.g[k] = c[1];
        p.b[k] = c[2];
    }
    n
}

/// [`deinterleave_scalar`] with byte shuffles for full blocks.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub fn deinterleave_avx2(px: &[u8], p: &mut Planes) -> usize {
    use std::arch::x86_64::*;
    if px.len() < BLOCK * 3 {
        return deinterleave_scalar(px, p);
    }
    // The shuffle index that yields zero.
    const Z: i8 = -1;
    // The 16-byte pattern in both lanes: each lane splits its own 16 pixels.
    let m = |v: [i8; 16]| {
        // SAFETY: a 16-byte load of a 16-byte array.
        _mm256_broadcastsi128_si256(unsafe { _mm_loadu_si128(v.as_ptr().cast()) })
    };
    let (ra, rb, rc) = (
        m([0, 3, 6, 9, 12, 15, Z, Z, Z, Z, Z, Z, Z, Z, Z, Z]),
        m([Z, Z, Z, Z, Z, Z, 2, 5, 8, 11, 14, Z, Z, Z, Z, Z]),
        m([Z, Z, Z, Z, Z, Z, Z, Z, Z, Z, Z, 1, 4, 7, 10, 13]),
    );
    let (ga, gb, gc) = (
        m([1, 4, 7, 10, 13, Z, Z, Z, Z, Z, Z, Z, Z, Z, Z, Z]),
        m([Z, Z, Z, Z, Z, 0, 3, 6, 9, 12, 15, Z, Z, Z, Z, Z]),
        m([Z, Z, Z, Z, Z, Z, Z, Z, Z, Z, Z, 2, 5, 8, 11, 14]),
    );
    let (ba, bb, bc) = (
        m([2, 5, 8, 11, 14, Z, Z, Z, Z, Z, Z, Z, Z, Z, Z, Z]),
        m([Z, Z, Z, Z, Z, 1, 4, 7, 10, 13, Z, Z, Z, Z, Z, Z]),
        m([Z, Z, Z, Z, Z, Z, Z, Z, Z, Z, 0, 3, 6, 9, 12, 15]),
    );
    // 32 pixels per half: the low lanes hold the bytes of pixels 0–15, the
    // high lanes those of 16–31, so each shuffle splits two quarters and
    // the planes come out in order. One 32-byte store per plane and half:
    // the colour passes read the planes back 32 bytes at a time, and a load
    // wider than the store it reads from cannot be forwarded.
    for half in 0..2 {
        // SAFETY: px holds 192 bytes (checked above), so bytes 96h..96h+96 are
        // in bounds; stores go to 32-byte slices of the 64-byte planes.
        unsafe {
            let src = px.as_ptr().add(96 * half);
            let lanes = |at: usize| _mm256_loadu2_m128i(src.add(48 + at).cast(), src.add(at).cast());
            let (a, b, c) = (lanes(0), lanes(16), lanes(32));
            let split = |x: __m256i, y: __m256i, z: __m256i| {
                _mm256_or_si256(_mm256_or_si256(_mm256_shuffle_epi8(a, x), _mm256_shuffle_epi8(b, y)), _mm256_shuffle_epi8(c, z))
            };
            _mm256_storeu_si256(p.r.as_mut_ptr().add(32 * half).cast(), split(ra, rb, rc));
            _mm256_storeu_si256(p.g.as_mut_ptr().add(32 * half).cast(), split(ga, gb, gc));
            _mm256_storeu_si256(p.b.as_mut_ptr().add(32 * half).cast(), split(ba, bb, bc));
        }
    }
    BLOCK
}

/// `fn $name(args) -> ret` that runs `$body` (an `#[inline(always)]`
/// function of the same arguments) compiled for `features` where the CPU
/// has AVX2, else as built: for loops the compiler vectorises. No fused
/// multiply-add is enabled, so floating-point results do not change. (Not
/// AVX-512 for floating point: its 512-bit lanes lower the core's clock for
/// what follows.)
macro_rules! avx2_build {
    ($(#[$m:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? = $body:ident, features = $features:literal) => {
        $(#[$m])*
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = $features)]
                fn built($($arg: $ty),*) $(-> $ret)? {
                    $body($($arg),*)
                }
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU supports AVX2, checked just above, and
                    // so the older features `features` may also name.
                    return unsafe { built($($arg),*) };
                }
            }
            $body($($arg),*)
        }
    };
}
pub(crate) use avx2_build;

/// Whether the CPU has AVX-512 F, BW, VL and VBMI (byte permutes).
/// Inlined: some callers ask per 64-sample chunk (the four cached feature
/// bits are then a few loads instead of a call).
#[cfg(target_arch = "x86_64")]
#[inline]
pub fn has_avx512_vbmi() -> bool {
    use std::arch::is_x86_feature_detected as has;
    has!("avx512f") && has!("avx512bw") && has!("avx512vl") && has!("avx512vbmi")
}

/// `table[x]` for each byte x of `v`: two two-register byte permutes (the
/// table's lower and upper 128 bytes) and a blend on x's top bit.
///
/// # Safety
/// The CPU must support AVX-512 F, BW and VBMI.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx512f,avx512bw,avx512vbmi")]
pub fn lookup_bytes_avx512_vbmi(v: std::arch::x86_64::__m512i, table: &[u8; 256]) -> std::arch::x86_64::__m512i {
    use std::arch::x86_64::*;
    // SAFETY: 64-byte loads inside the 256-byte table.
    let part = |k: usize| unsafe { _mm512_loadu_si512(table.as_ptr().add(64 * k).cast()) };
    _mm512_mask_blend_epi8(
        _mm512_movepi8_mask(v),
        _mm512_permutex2var_epi8(part(0), v, part(1)),
        _mm512_permutex2var_epi8(part(2), v, part(3)),
    )
}

/// [`lookup_bytes_avx512_vbmi`] for bytes below 128 only (their top bit
/// clear): one two-register permute of the table's lower half.
///
/// # Safety
/// The CPU must support AVX-512 F, BW and VBMI.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx512f,avx512bw,avx512vbmi")]
pub fn lookup_low_bytes_avx512_vbmi(v: std::arch::x86_64::__m512i, table: &[u8; 256]) -> std::arch::x86_64::__m512i {
    use std::arch::x86_64::*;
    // SAFETY: 64-byte loads at bytes 0 and 64 of the 256-byte table.
    let part = |k: usize| unsafe { _mm512_loadu_si512(table.as_ptr().add(64 * k).cast()) };
    _mm512_permutex2var_epi8(part(0), v, part(1))
}

/// Whether the CPU has [`has_avx512_vbmi`]'s features and VNNI (byte dot products).
#[cfg(target_arch = "x86_64")]
#[inline]
pub fn has_avx512_vbmi_vnni() -> bool {
    has_avx512_vbmi() && std::arch::is_x86_feature_detected!("avx512vnni")
}

/// A block's bytes (up to 192: a row's last block may be short) in three
/// registers, bytes past the slice zero (black pixels), by masked loads.
///
/// # Safety
/// The CPU must support AVX-512 F and BW.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx512f,avx512bw")]
pub fn load_block_avx512(px: &[u8]) -> [std::arch::x86_64::__m512i; 3] {
    use std::arch::x86_64::{_mm512_loadu_si512, _mm512_maskz_loadu_epi8};
    if let Ok(full) = <&[u8; BLOCK * 3]>::try_from(px) {
        // Plain loads for the full blocks (all but a row's last): the
        // masks cost more scalar work per block than the loads.
        // SAFETY: 64-byte loads at 0, 64 and 128 of a 192-byte array.
        return [0, 1, 2].map(|k| unsafe { _mm512_loadu_si512(full.as_ptr().add(64 * k).cast()) });
    }
    assert!(px.len() <= BLOCK * 3, "a block holds 64 pixels");
    [0, 1, 2].map(|k| {
        let present = valid_bits(px.len().saturating_sub(64 * k));
        // SAFETY: the masked load reads only the bytes its mask selects,
        // the slice's bytes 64k … 64k+63 that exist; the pointer is only
        // formed (wrapping) past the slice, never read there.
        unsafe { _mm512_maskz_loadu_epi8(present, px.as_ptr().wrapping_add(64 * k).cast()) }
    })
}

/// One block (a row's last, short one padded with black) split into R, G
/// and B registers: each plane is two byte permutes of the three 64-byte
/// loads (bytes 0..128, then 128..192).
///
/// # Safety
/// The CPU must support AVX-512 F, BW and VBMI.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx512f,avx512bw,avx512vbmi")]
pub fn deinterleave_avx512_vbmi(px: &[u8]) -> [std::arch::x86_64::__m512i; 3] {
    split_block_avx512_vbmi(load_block_avx512(px))
}

/// The even pixels 0, 2 … 62 of one block (short ones padded as in
/// [`deinterleave_avx512_vbmi`]) split into R, G and B (32 bytes each).
///
/// # Safety
/// The CPU must support AVX-512 F, BW and VBMI.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx512f,avx512bw,avx512vbmi")]
pub fn deinterleave_even_avx512_vbmi(px: &[u8]) -> [std::arch::x86_64::__m256i; 3] {
    split_avx512_vbmi(load_block_avx512(px), &EVEN_PERMUTES).map(|v| std::arch::x86_64::_mm512_castsi512_si256(v))
}

/// The even lanes 0, 2 … 62 of three planes (as split by
/// [`split_block_avx512_vbmi`]): the pixels [`deinterleave_even_avx512_vbmi`]
/// takes from the same block, one byte permute per plane.
///
/// # Safety
/// The CPU must support AVX-512 F, BW and VBMI.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx512f,avx512bw,avx512vbmi")]
pub fn even_lanes_avx512_vbmi(planes: [std::arch::x86_64::__m512i; 3]) -> [std::arch::x86_64::__m256i; 3] {
    use std::arch::x86_64::*;
    const EVEN: [u8; BLOCK] = {
        let mut i = [0u8; BLOCK];
        let mut k = 0;
        while k < BLOCK / 2 {
            i[k] = 2 * k as u8;
            k += 1;
        }
        i
    };
    // SAFETY: a 64-byte load of the 64-byte index array.
    let index = unsafe { _mm512_loadu_si512(EVEN.as_ptr().cast()) };
    planes.map(|p| _mm512_castsi512_si256(_mm512_permutexvar_epi8(index, p)))
}

/// A block loaded by [`load_block_avx512`] split into R, G and B, as
/// [`deinterleave_avx512_vbmi`] splits it.
///
/// # Safety
/// The CPU must support AVX-512 F, BW and VBMI.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx512f,avx512bw,avx512vbmi")]
pub fn split_block_avx512_vbmi(block: [std::arch::x86_64::__m512i; 3]) -> [std::arch::x86_64::__m512i; 3] {
    split_avx512_vbmi(block, &PERMUTES)
}

/// A block loaded by [`load_block_avx512`] as four registers of 16 pixels,
/// each pixel a dword of bytes R, G, B, 0 (for `vpdpbusd` dot products).
///
/// # Safety
/// The CPU must support AVX-512 F, BW and VBMI.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx512f,avx512bw,avx512vbmi")]
pub fn pixel_dwords_avx512_vbmi([a, b, c]: [std::arch::x86_64::__m512i; 3]) -> [std::arch::x86_64::__m512i; 4] {
    use std::arch::x86_64::*;
    // SAFETY: 64-byte loads of the 64-byte index arrays.
    let index = |g: usize| unsafe { _mm512_loadu_si512(DWORD_PERMUTES[g].as_ptr().cast()) };
    const RGB_BYTES: u64 = 0x7777_7777_7777_7777;
    [
        _mm512_maskz_permutexvar_epi8(RGB_BYTES, index(0), a),
        _mm512_maskz_permutex2var_epi8(RGB_BYTES, a, index(1), b),
        _mm512_maskz_permutex2var_epi8(RGB_BYTES, b, index(2), c),
        _mm512_maskz_permutexvar_epi8(RGB_BYTES, index(3), c),
    ]
}

/// Group g's byte 4j + ch is the block's byte 48g + 3j + ch, counted from
/// the first of the (one or two) registers it is permuted from: a, a‖b, b‖c, c.
#[cfg(target_arch = "x86_64")]
const DWORD_PERMUTES: [[u8; BLOCK]; 4] = {
    let mut p = [[0u8; BLOCK]; 4];
    let base = [0, 0, 64, 128];
    let mut g = 0;
    while g < 4 {
        let mut j = 0;
        while j < 16 {
            let mut ch = 0;
            while ch < 3 {
                p[g][4 * j + ch] = (48 * g + 3 * j + ch - base[g]) as u8;
                ch += 1;
            }
            j += 1;
        }
        g += 1;
    }
    p
};

#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx512f,avx512bw,avx512vbmi")]
fn split_avx512_vbmi([a, b, c]: [std::arch::x86_64::__m512i; 3], permutes: &[Permute; 3]) -> [std::arch::x86_64::__m512i; 3] {
    use std::arch::x86_64::*;
    // SAFETY: 64-byte loads of the 64-byte index arrays.
    let index = |i: &[u8; BLOCK]| unsafe { _mm512_loadu_si512(i.as_ptr().cast()) };
    std::array::from_fn(|ch| {
        let Permute { low, high, from_c } = &permutes[ch];
        _mm512_mask_permutexvar_epi8(_mm512_permutex2var_epi8(a, index(low), b), *from_c, index(high), c)
    })
}

/// Where lane k of a plane comes from: byte 3k + channel of the block, in
/// a‖b (`low`, 7 bits) while below 128, else in c (`high`, lanes `from_c`).
#[cfg(target_arch = "x86_64")]
struct Permute {
    low: [u8; BLOCK],
    high: [u8; BLOCK],
    from_c: u64,
}

#[cfg(target_arch = "x86_64")]
const PERMUTES: [Permute; 3] = [permute(0, 1), permute(1, 1), permute(2, 1)];
#[cfg(target_arch = "x86_64")]
const EVEN_PERMUTES: [Permute; 3] = [permute(0, 2), permute(1, 2), permute(2, 2)];

/// Lane k takes pixel `stride·k` (lanes past the block take byte 0).
#[cfg(target_arch = "x86_64")]
const fn permute(channel: usize, stride: usize) -> Permute {
    let mut p = Permute { low: [0; BLOCK], high: [0; BLOCK], from_c: 0 };
    let mut k = 0;
    while k * stride < BLOCK {
        let at = 3 * stride * k + channel;
        p.low[k] = (at & 127) as u8;
        p.high[k] = (at & 63) as u8;
        if at >= 128 {
            p.from_c |= 1 << k;
        }
        k += 1;
    }
    p
}

/// The positions of the set bits of `word`, lowest first.
#[inline]
pub fn set_bits(mut word: u64) -> impl Iterator<Item = usize> {
    std::iter::from_fn(move || {
        let k = (word != 0).then(|| word.trailing_zeros() as usize)?;
        word &= word - 1;
        Some(k)
    })
}

/// The bits of a block's first `n` pixels.
#[inline]
pub fn valid_bits(n: usize) -> u64 {
    if n >= BLOCK {
        u64::MAX
    } else {
        (1u64 << n) - 1
    }
}

/// The lower and upper 32 bytes of a register (each half of a block's
/// 64 bytes, for arithmetic on 16-bit lanes).
///
/// # Safety
/// The CPU must support AVX-512 F.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx512f")]
pub fn halves_avx512(v: std::arch::x86_64::__m512i) -> [std::arch::x86_64::__m256i; 2] {
    use std::arch::x86_64::{_mm512_castsi512_si256, _mm512_extracti64x4_epi64};
    [_mm512_castsi512_si256(v), _mm512_extracti64x4_epi64::<1>(v)]
}

/// Planes loaded into registers, as [`deinterleave_avx512_vbmi`] gives them.
///
/// # Safety
/// The CPU must support AVX-512 F.
#[cfg(target_arch = "x86_64")]
#[inline]
#[target_feature(enable = "avx512f")]
pub fn load_planes_avx512(p: &Planes) -> [std::arch::x86_64::__m512i; 3] {
    // SAFETY: 64-byte loads of 64-byte arrays.
    [&p.r, &p.g, &p.b].map(|plane| unsafe { std::arch::x86_64::_mm512_loadu_si512(plane.as_ptr().cast()) })
}

/// Stores registers of [`deinterleave_avx512_vbmi`] into planes (for the tests).
///
/// # Safety
/// The CPU must support AVX-512 F.
#[cfg(all(test, target_arch = "x86_64"))]
#[inline]
#[target_feature(enable = "avx512f")]
pub fn store_planes_avx512(rgb: [std::arch::x86_64::__m512i; 3], p: &mut Planes) {
    use std::arch::x86_64::_mm512_storeu_si512;
    // SAFETY: 64-byte stores into 64-byte arrays.
    unsafe {
        _mm512_storeu_si512(p.r.as_mut_ptr().cast(), rgb[0]);
        _mm512_storeu_si512(p.g.as_mut_ptr().cast(), rgb[1]);
        _mm512_storeu_si512(p.b.as_mut_ptr().cast(), rgb[2]);
    }
}

/// Packs 64 flag bytes (0 or 0xFF) into a word, bit k = byte k.
#[inline(always)]
pub fn pack_flags_scalar(flags: &[u8; BLOCK]) -> u64 {
    flags.iter().enumerate().fold(0u64, |w, (k, &f)| w | (((f & 1) as u64) << k))
}

/// [`pack_flags_scalar`] with byte-sign masks.
///
/// # Safety
/// The CPU must support AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
pub fn pack_flags_avx2(flags: &[u8; BLOCK]) -> u64 {
    use std::arch::x86_64::*;
    // SAFETY: two 32-byte loads from a 64-byte array.
    unsafe {
        let lo = _mm256_movemask_epi8(_mm256_loadu_si256(flags.as_ptr().cast())) as u32 as u64;
        let hi = _mm256_movemask_epi8(_mm256_loadu_si256(flags.as_ptr().add(32).cast())) as u32 as u64;
        lo | (hi << 32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shuffled_split_equals_scalar_split() {
        let px: Vec<u8> = (0..BLOCK * 3).map(|i| (i * 7 % 251) as u8).collect();
        let (mut a, mut b) = (Planes::default(), Planes::default());
        assert_eq!(deinterleave_scalar(&px, &mut a), BLOCK);
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 is present, checked above.
            assert_eq!(unsafe { deinterleave_avx2(&px, &mut b) }, BLOCK);
            assert_eq!((a.r, a.g, a.b), (b.r, b.g, b.b));
        }
        assert_eq!(deinterleave_scalar(&px[..30], &mut b), 10);
        let mut flags = [0u8; BLOCK];
        [0usize, 5, 31, 32, 63].iter().for_each(|&k| flags[k] = 0xFF);
        let want = (1u64 << 0) | (1 << 5) | (1 << 31) | (1 << 32) | (1 << 63);
        assert_eq!(pack_flags_scalar(&flags), want);
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 is present, checked above.
            assert_eq!(unsafe { pack_flags_avx2(&flags) }, want);
        }
        assert_eq!(b.r[9], px[27]);
        #[cfg(target_arch = "x86_64")]
        if has_avx512_vbmi() {
            let mut c = Planes::default();
            // SAFETY: AVX-512 F, BW and VBMI are present, checked above.
            unsafe { store_planes_avx512(deinterleave_avx512_vbmi(&px[..BLOCK * 3]), &mut c) };
            assert_eq!((a.r, a.g, a.b), (c.r, c.g, c.b));
            let mut even = [[0u8; 32]; 3];
            // SAFETY: AVX-512 F, BW and VBMI are present, checked above; 32-byte stores into 32-byte arrays.
            unsafe {
                let rgb = deinterleave_even_avx512_vbmi(&px[..BLOCK * 3]);
                (0..3).for_each(|ch| std::arch::x86_64::_mm256_storeu_si256(even[ch].as_mut_ptr().cast(), rgb[ch]));
            }
            // A short block: its pixels, then black.
            let mut d = Planes::default();
            // SAFETY: AVX-512 F, BW and VBMI are present, checked above.
            unsafe { store_planes_avx512(deinterleave_avx512_vbmi(&px[..30]), &mut d) };
            assert!((0..BLOCK).all(|k| (d.r[k], d.g[k], d.b[k]) == if k < 10 { (a.r[k], a.g[k], a.b[k]) } else { (0, 0, 0) }));
            let planes = [a.r, a.g, a.b];
            for ch in 0..3 {
                assert_eq!(even[ch].to_vec(), planes[ch].iter().step_by(2).copied().collect::<Vec<u8>>(), "channel {ch}");
            }
        }
    }
}
