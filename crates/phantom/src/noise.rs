//! Deterministic Gaussian noise, independent of evaluation order.
//!
//! Method: a counter-based generator — SplitMix64 (Steele, Lea & Flood 2014, "Fast splittable
//! pseudorandom number generators", OOPSLA) applied to `seed` and the sample's index — gives two
//! uniform 53-bit numbers per sample, turned into one standard normal by the Box–Muller transform
//! (Box & Muller 1958). Because each sample depends only on `(seed, index)`, volumes filled in
//! parallel are byte-identical whatever the thread count.

/// SplitMix64's output function of `x`.
#[inline]
fn splitmix64(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

/// A uniform number in (0, 1] from 53 random bits.
#[inline]
fn unit(x: u64) -> f64 {
    ((x >> 11) as f64 + 1.0) * (1.0 / (1u64 << 53) as f64)
}

/// The standard normal sample number `index` of the stream `seed`.
#[inline]
pub fn gaussian(seed: u64, index: u64) -> f64 {
    let base = splitmix64(seed ^ 0xD1B5_4A32_D192_ED03).wrapping_add(index.wrapping_mul(2));
    let u1 = unit(splitmix64(base));
    let u2 = unit(splitmix64(base.wrapping_add(1)));
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moments_and_one_sigma_fraction_match_the_standard_normal() {
        let n = 200_000u64;
        let (mut s, mut s2, mut s4, mut within) = (0.0, 0.0, 0.0, 0u64);
        for i in 0..n {
            let g = gaussian(7, i);
            s += g;
            s2 += g * g;
            s4 += g * g * g * g;
            within += u64::from(g.abs() < 1.0);
        }
        let nf = n as f64;
        let mean = s / nf;
        let var = s2 / nf - mean * mean;
        // Standard normal: mean 0, variance 1, kurtosis 3, P(|g| < 1) = erf(1/√2) = 0.682689.
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.01, "variance {var}");
        assert!((s4 / nf - 3.0).abs() < 0.06, "fourth moment {}", s4 / nf);
        assert!((within as f64 / nf - 0.682689).abs() < 0.005);
        // Streams differ by seed and are reproducible.
        assert_ne!(gaussian(1, 5), gaussian(2, 5));
        assert_eq!(gaussian(1, 5), gaussian(1, 5));
    }
}
