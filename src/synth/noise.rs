//! Deterministic smooth random functions: the texture of the ring, the
//! unevenness of the background and the variations along a fibre.

use rand::Rng;

/// A hash of a lattice point to [−1, 1] (splitmix64), so 2-D noise needs no
/// stored table and is the same wherever it is evaluated.
fn lattice(seed: u64, ix: i64, iy: i64) -> f64 {
    let mut z = seed
        ^ (ix as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (iy as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

/// Value noise in [−1, 1] with features of about `scale` pixels.
pub fn value_noise(seed: u64, x: f64, y: f64, scale: f64) -> f64 {
    let (u, v) = (x / scale, y / scale);
    let (ix, iy) = (u.floor(), v.floor());
    let (fx, fy) = (u - ix, v - iy);
    let (sx, sy) = (fx * fx * (3.0 - 2.0 * fx), fy * fy * (3.0 - 2.0 * fy));
    let (ix, iy) = (ix as i64, iy as i64);
    let a = lattice(seed, ix, iy);
    let b = lattice(seed, ix + 1, iy);
    let c = lattice(seed, ix, iy + 1);
    let d = lattice(seed, ix + 1, iy + 1);
    let top = a + sx * (b - a);
    let bottom = c + sx * (d - c);
    top + sy * (bottom - top)
}

/// A smooth random function of one variable: a few sinusoids of random
/// wavelength and phase, normalised to unit RMS.
#[derive(Debug, Clone, PartialEq)]
pub struct Wiggle {
    terms: Vec<(f64, f64, f64)>,
}

impl Wiggle {
    /// `n` terms with wavelengths between `min_wavelength` and `max_wavelength`.
    pub fn new<R: Rng>(rng: &mut R, n: usize, min_wavelength: f64, max_wavelength: f64) -> Self {
        let norm = (2.0 / n.max(1) as f64).sqrt();
        let terms = (0..n)
            .map(|_| {
                let wl = rng.gen_range(min_wavelength..=max_wavelength);
                let phase = rng.gen_range(0.0..std::f64::consts::TAU);
                let amp = norm * rng.gen_range(0.5..1.5);
                (std::f64::consts::TAU / wl, phase, amp)
            })
            .collect();
        Wiggle { terms }
    }

    /// The value at `s`.
    pub fn at(&self, s: f64) -> f64 {
        self.terms
            .iter()
            .map(|&(k, ph, a)| a * (k * s + ph).sin())
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn value_noise_is_bounded_and_continuous() {
        for i in 0..1000 {
            let x = i as f64 * 0.37;
            let v = value_noise(7, x, 2.0 * x, 10.0);
            assert!((-1.0..=1.0).contains(&v));
            let w = value_noise(7, x + 0.01, 2.0 * x, 10.0);
            assert!((v - w).abs() < 0.01);
        }
    }
}
