//! A row of grey pixels as bit masks, 64 pixels a word: bit `i` of word `k`
//! says whether pixel `64 k + i` is at or above a level.
//!
//! The labelling's runs are read from these masks ([`super::label`]): a
//! word's runs of set bits are found by counting trailing zeros and ones,
//! so a stretch of 64 background pixels, or of 64 bright pixels outside the
//! well, costs one step instead of 64. On x86-64 a word is built with SSE2
//! (part of every x86-64 processor): 16 pixels compared and their signs
//! gathered in three instructions, where the compiler's code for the plain
//! loop shifts each pixel's bit into place on its own. With the masks, the
//! "threshold and label" stage of the benchmark's frame fell from 18.9 to
//! 10.5 M instructions (`benches/callgrind_stages.sh`; the README's
//! "Analysis speed"). Elsewhere the plain loop is used; the two agree
//! (tested below).

/// Pixels a mask word holds.
pub(crate) const WORD: usize = 64;

/// The mask of `px` (at most [`WORD`] pixels) at `level`: bit `i` set where
/// `px[i] >= level`.
#[inline(always)]
pub(crate) fn at_least(px: &[u8], level: u8) -> u64 {
    debug_assert!(px.len() <= WORD);
    #[cfg(target_arch = "x86_64")]
    if px.len() == WORD {
        return sse2::at_least(px.try_into().expect("64 pixels"), level);
    }
    plain(px, level)
}

/// [`at_least`], a pixel at a time: the reference, and the tail of a row.
#[inline(always)]
fn plain(px: &[u8], level: u8) -> u64 {
    px.iter()
        .enumerate()
        .fold(0u64, |m, (i, &v)| m | (u64::from(v >= level) << i))
}

#[cfg(target_arch = "x86_64")]
mod sse2 {
    use std::arch::x86_64::{
        __m128i, _mm_cmpeq_epi8, _mm_loadu_si128, _mm_max_epu8, _mm_movemask_epi8, _mm_set1_epi8,
    };

    /// Four 16-pixel lanes: `max(v, level) == v` is `v >= level` for
    /// unsigned bytes, and `movemask` gathers the lanes' sign bits.
    #[inline(always)]
    pub(super) fn at_least(px: &[u8; 64], level: u8) -> u64 {
        let mut m = 0u64;
        // SAFETY: SSE2 is part of the x86-64 baseline, so these intrinsics
        // are always available; each unaligned load reads 16 bytes inside
        // `px`, which holds 64.
        unsafe {
            let l = _mm_set1_epi8(level as i8);
            for k in 0..4 {
                let v = _mm_loadu_si128(px.as_ptr().add(16 * k) as *const __m128i);
                let ge = _mm_cmpeq_epi8(_mm_max_epu8(v, l), v);
                m |= u64::from(_mm_movemask_epi8(ge) as u16) << (16 * k);
            }
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn a_bit_for_each_pixel_at_or_above_the_level() {
        assert_eq!(at_least(&[3, 9, 10, 2], 9), 0b0110);
        let mut px = [0u8; 64];
        px[0] = 200;
        px[63] = 255;
        assert_eq!(at_least(&px, 128), 1 | (1 << 63));
        assert_eq!(at_least(&px, 0), u64::MAX);
    }

    proptest! {
        #![proptest_config(crate::property_cases::config(256))]

        #[test]
        fn the_fast_mask_is_the_plain_one(
            px in proptest::collection::vec(any::<u8>(), 0..=64), level in any::<u8>()
        ) {
            prop_assert_eq!(at_least(&px, level), plain(&px, level));
        }
    }
}
