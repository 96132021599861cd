//! The flood along the brightest way: the pixels of no part go to the part
//! that reaches them first when the brightest pixel on the front is taken
//! first, ties in the order reached.
//!
//! Hand-written as a bucket queue, one first-in-first-out queue per grey
//! level, instead of a binary heap of (grey, order) pairs: a pixel is pushed
//! once for each neighbour that reaches it, and on the benchmark frame's
//! cluster of crossing fibres (24,613 px) the heap's sifting was most of the
//! division's flood. Taking from the brightest non-empty queue, each queue
//! in the order pushed, takes the entries in exactly the heap's order, since
//! the order reached only grows (tested against the heap below).

use std::collections::VecDeque;

/// Not in a part.
pub(super) const NO_PART: u32 = u32::MAX;

/// No neighbour.
pub(super) const NO_PIXEL: u32 = u32::MAX;

/// Floods `part` (a part per pixel, or [`NO_PART`]) over the pixels of no
/// part: each goes to the part whose front reaches it first over the
/// brightest way, `grey` being the pixels' levels and `nb` their
/// neighbours ([`NO_PIXEL`] for none), in the order they are visited.
/// Pixels no part reaches stay [`NO_PART`].
pub(super) fn flood_brightest(grey: &[u8], nb: &[[u32; 8]], part: &mut [u32]) {
    let mut front = Front::default();
    for i in 0..part.len() {
        if part[i] == NO_PART {
            continue;
        }
        for n in nb[i] {
            if n != NO_PIXEL && part[n as usize] == NO_PART {
                front.push(grey[n as usize], n, part[i]);
            }
        }
    }
    while let Some((i, k)) = front.pop() {
        let i = i as usize;
        if part[i] != NO_PART {
            continue;
        }
        part[i] = k;
        for n in nb[i] {
            if n != NO_PIXEL && part[n as usize] == NO_PART {
                front.push(grey[n as usize], n, k);
            }
        }
    }
}

/// The flood's front: per grey level, the pixels reached and the part
/// reaching each, in the order reached.
struct Front {
    /// One queue per grey level.
    queues: Vec<VecDeque<(u32, u32)>>,
    /// No queue above this level holds an entry.
    top: usize,
}

impl Default for Front {
    fn default() -> Self {
        Front {
            queues: (0..256).map(|_| VecDeque::new()).collect(),
            top: 0,
        }
    }
}

impl Front {
    /// Pixel `i`, of level `grey`, reached by part `k`.
    fn push(&mut self, grey: u8, i: u32, k: u32) {
        self.queues[grey as usize].push_back((i, k));
        self.top = self.top.max(grey as usize);
    }

    /// The brightest pixel reached first, and its part.
    fn pop(&mut self) -> Option<(u32, u32)> {
        loop {
            if let Some(e) = self.queues[self.top].pop_front() {
                return Some(e);
            }
            if self.top == 0 {
                return None;
            }
            self.top -= 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The obvious flood: a binary heap of (grey, first reached).
    fn flood_by_heap(grey: &[u8], nb: &[[u32; 8]], part: &mut [u32]) {
        let mut front = std::collections::BinaryHeap::new();
        let mut order: u64 = 0;
        let mut push = |front: &mut std::collections::BinaryHeap<_>, n: u32, k: u32| {
            front.push((grey[n as usize], std::cmp::Reverse(order), n, k));
            order += 1;
        };
        for i in 0..part.len() {
            if part[i] == NO_PART {
                continue;
            }
            for n in nb[i] {
                if n != NO_PIXEL && part[n as usize] == NO_PART {
                    push(&mut front, n, part[i]);
                }
            }
        }
        while let Some((_, _, i, k)) = front.pop() {
            if part[i as usize] != NO_PART {
                continue;
            }
            part[i as usize] = k;
            for n in nb[i as usize] {
                if n != NO_PIXEL && part[n as usize] == NO_PART {
                    push(&mut front, n, k);
                }
            }
        }
    }

    /// A `w × h` grid with pixels missing where `hole`, its 8-neighbours
    /// in the order the division visits them.
    fn grid(w: usize, h: usize, hole: &[bool]) -> Vec<[u32; 8]> {
        let at = |x: i64, y: i64| {
            if x < 0 || y < 0 || x >= w as i64 || y >= h as i64 || hole[y as usize * w + x as usize]
            {
                NO_PIXEL
            } else {
                (y as usize * w + x as usize) as u32
            }
        };
        (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as i64, (i / w) as i64);
                [
                    at(x - 1, y - 1),
                    at(x, y - 1),
                    at(x + 1, y - 1),
                    at(x - 1, y),
                    at(x + 1, y),
                    at(x - 1, y + 1),
                    at(x, y + 1),
                    at(x + 1, y + 1),
                ]
            })
            .collect()
    }

    #[test]
    fn the_brighter_way_wins_and_ties_go_to_the_first_reached() {
        // Parts 0 and 1 seed the ends of a row: 0's front runs along the
        // bright pixels and takes the first dark one (10) before 1 does,
        // having reached it first; 1 keeps the dark pixel it reached first.
        let grey = [0, 200, 200, 50, 10, 10, 0];
        let nb: Vec<[u32; 8]> = (0..7u32)
            .map(|i| {
                let mut n = [NO_PIXEL; 8];
                if i > 0 {
                    n[3] = i - 1;
                }
                if i < 6 {
                    n[4] = i + 1;
                }
                n
            })
            .collect();
        let mut part = [0, NO_PART, NO_PART, NO_PART, NO_PART, NO_PART, 1];
        flood_brightest(&grey, &nb, &mut part);
        assert_eq!(part, [0, 0, 0, 0, 0, 1, 1]);
    }

    proptest! {
        #![proptest_config(crate::property_cases::config(256))]

        #[test]
        fn the_bucket_queue_floods_as_the_heap_does(
            (w, h, grey, hole, seed) in (1usize..14, 1usize..14).prop_flat_map(|(w, h)| (
                Just(w),
                Just(h),
                prop::collection::vec(prop_oneof![0u8..4, any::<u8>()], w * h),
                prop::collection::vec(prop::bool::weighted(0.2), w * h),
                prop::collection::vec(prop_oneof![6 => Just(NO_PART), 1 => 0u32..3], w * h),
            ))
        ) {
            let nb = grid(w, h, &hole);
            let seeds: Vec<u32> = seed
                .iter()
                .zip(&hole)
                .map(|(&s, &out)| if out { NO_PART } else { s })
                .collect();
            let (mut fast, mut plain) = (seeds.clone(), seeds);
            flood_brightest(&grey, &nb, &mut fast);
            flood_by_heap(&grey, &nb, &mut plain);
            prop_assert_eq!(fast, plain);
        }
    }
}
