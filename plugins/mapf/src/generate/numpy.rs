//! numpy's `default_rng(seed)`, as far as POGEMA's placement draws from it: the seed
//! through `SeedSequence` into `PCG64`, and `Generator.shuffle` on a list. Bit for bit,
//! so that dtzoo places agents where POGEMA does without Python.

/// numpy's `SeedSequence(seed)` (no spawn key): the pool its `generate_state` reads.
struct SeedSequence {
    pool: [u32; 4],
}

const INIT_A: u32 = 0x43b0_d7e5;
const MULT_A: u32 = 0x931e_8875;
const INIT_B: u32 = 0x8b51_f9dd;
const MULT_B: u32 = 0x58f3_8ded;
const MIX_MULT_L: u32 = 0xca01_f9dd;
const MIX_MULT_R: u32 = 0x4973_f715;
const XSHIFT: u32 = 16;

impl SeedSequence {
    fn new(seed: u64) -> SeedSequence {
        // The entropy as numpy coerces an integer: 32-bit words, least significant first.
        let entropy: Vec<u32> = if seed >> 32 == 0 {
            vec![seed as u32]
        } else {
            vec![seed as u32, (seed >> 32) as u32]
        };
        let mut hash = INIT_A;
        let mut hashmix = |value: u32| {
            let mut v = value ^ hash;
            hash = hash.wrapping_mul(MULT_A);
            v = v.wrapping_mul(hash);
            v ^ (v >> XSHIFT)
        };
        let mut pool = [0u32; 4];
        for (i, slot) in pool.iter_mut().enumerate() {
            *slot = hashmix(entropy.get(i).copied().unwrap_or(0));
        }
        for src in 0..pool.len() {
            for dst in 0..pool.len() {
                if src != dst {
                    let h = hashmix(pool[src]);
                    pool[dst] = mix(pool[dst], h);
                }
            }
        }
        SeedSequence { pool }
    }

    /// `generate_state(n, uint32)`.
    fn words(&self, n: usize) -> Vec<u32> {
        let mut hash = INIT_B;
        (0..n)
            .map(|i| {
                let mut v = self.pool[i % self.pool.len()] ^ hash;
                hash = hash.wrapping_mul(MULT_B);
                v = v.wrapping_mul(hash);
                v ^ (v >> XSHIFT)
            })
            .collect()
    }
}

fn mix(x: u32, y: u32) -> u32 {
    let r = MIX_MULT_L
        .wrapping_mul(x)
        .wrapping_sub(MIX_MULT_R.wrapping_mul(y));
    r ^ (r >> XSHIFT)
}

/// numpy's `PCG64` (XSL-RR, 128-bit state) with its buffered 32-bit draws.
pub struct Pcg64 {
    state: u128,
    inc: u128,
    half: Option<u32>,
}

const MULTIPLIER: u128 = (2_549_297_995_355_413_924u128 << 64) + 4_865_540_595_714_422_341;

impl Pcg64 {
    /// `numpy.random.default_rng(seed)`'s bit generator.
    pub fn from_seed(seed: u64) -> Pcg64 {
        let w = SeedSequence::new(seed).words(8);
        let u64_at = |i: usize| u64::from(w[2 * i]) | (u64::from(w[2 * i + 1]) << 32);
        let init_state = (u128::from(u64_at(0)) << 64) | u128::from(u64_at(1));
        let init_seq = (u128::from(u64_at(2)) << 64) | u128::from(u64_at(3));
        let mut rng = Pcg64 {
            state: 0,
            inc: (init_seq << 1) | 1,
            half: None,
        };
        rng.step();
        rng.state = rng.state.wrapping_add(init_state);
        rng.step();
        rng
    }

    fn step(&mut self) {
        self.state = self.state.wrapping_mul(MULTIPLIER).wrapping_add(self.inc);
    }

    pub fn next_u64(&mut self) -> u64 {
        self.step();
        let (hi, lo) = ((self.state >> 64) as u64, self.state as u64);
        (hi ^ lo).rotate_right((self.state >> 122) as u32)
    }

    /// A 32-bit draw: the low half of a fresh 64-bit draw, then its high half.
    pub fn next_u32(&mut self) -> u32 {
        if let Some(h) = self.half.take() {
            return h;
        }
        let v = self.next_u64();
        self.half = Some((v >> 32) as u32);
        v as u32
    }

    /// A uniform integer in `0..=max` by masked rejection (numpy's `random_interval`).
    pub fn interval(&mut self, max: u64) -> u64 {
        if max == 0 {
            return 0;
        }
        let mask = u64::MAX >> max.leading_zeros();
        if max <= u64::from(u32::MAX) {
            loop {
                let v = u64::from(self.next_u32()) & mask;
                if v <= max {
                    return v;
                }
            }
        }
        loop {
            let v = self.next_u64() & mask;
            if v <= max {
                return v;
            }
        }
    }

    /// A uniform double in [0, 1) from the top 53 bits of a draw (numpy's `next_double`).
    pub fn next_double(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / 9_007_199_254_740_992.0)
    }

    /// `Generator.binomial(1, p)`: 1 with probability `p`, drawn as numpy's
    /// `random_binomial` does for one trial (by inversion, on `1 - p` when `p > 0.5`).
    pub fn binomial_one(&mut self, p: f64) -> u64 {
        if p == 0.0 {
            0
        } else if p <= 0.5 {
            self.binomial_inversion(1, p)
        } else {
            1 - self.binomial_inversion(1, 1.0 - p)
        }
    }

    /// numpy's `random_binomial_inversion`, step for step (for `n * p <= 30`).
    fn binomial_inversion(&mut self, n: u64, p: f64) -> u64 {
        let q = 1.0 - p;
        let qn = (n as f64 * q.ln()).exp();
        let np = n as f64 * p;
        let bound = (n as f64).min(np + 10.0 * (np * q + 1.0).sqrt()) as u64;
        let mut x = 0;
        let mut px = qn;
        let mut u = self.next_double();
        while u > px {
            x += 1;
            if x > bound {
                x = 0;
                px = qn;
                u = self.next_double();
            } else {
                u -= px;
                px = ((n - x + 1) as f64 * p * px) / (x as f64 * q);
            }
        }
        x
    }

    /// `Generator.shuffle` of a list: Fisher–Yates from the back.
    pub fn shuffle<T>(&mut self, items: &mut [T]) {
        for i in (1..items.len()).rev() {
            let j = self.interval(i as u64) as usize;
            items.swap(i, j);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Printed by numpy 1.26: `default_rng(s).bit_generator.random_raw(3)` and
    /// `rng = default_rng(s); l = list(range(10)); rng.shuffle(l)`.
    #[test]
    fn draws_as_numpy_does() {
        let mut r = Pcg64::from_seed(0);
        let raw: Vec<u64> = (0..3).map(|_| r.next_u64()).collect();
        assert_eq!(raw, NUMPY_RAW_0);
        let mut l: Vec<u32> = (0..10).collect();
        Pcg64::from_seed(0).shuffle(&mut l);
        assert_eq!(l, NUMPY_SHUFFLE_0);
        let mut l: Vec<u32> = (0..1000).collect();
        Pcg64::from_seed(12_345_678_901).shuffle(&mut l);
        assert_eq!(&l[..8], NUMPY_SHUFFLE_BIG);
    }

    /// `default_rng(s).binomial(1, p, (h, w))` in numpy 1.26, 1 drawn as `#`.
    #[test]
    fn bernoulli_draws_as_numpy_does() {
        for (seed, p, rows) in NUMPY_BINOMIAL {
            let mut r = Pcg64::from_seed(seed);
            for row in rows {
                let drawn: String = (0..row.len())
                    .map(|_| if r.binomial_one(p) == 1 { '#' } else { '.' })
                    .collect();
                assert_eq!(drawn, *row, "seed {seed}, p {p}");
            }
        }
    }

    const NUMPY_BINOMIAL: [(u64, f64, &[&str]); 3] = [
        (0, 0.3, &["....##", ".#.##.", "#.#.#.", "......"]),
        (7, 0.2, &[".#...", "#.#..", "....."]),
        (3, 0.7, &["##.#", "####", ".###"]),
    ];

    const NUMPY_RAW_0: [u64; 3] = [
        11_749_869_230_777_074_271,
        4_976_686_463_289_251_617,
        755_828_109_848_996_024,
    ];
    const NUMPY_SHUFFLE_0: [u32; 10] = [4, 6, 2, 7, 3, 5, 9, 0, 8, 1];
    const NUMPY_SHUFFLE_BIG: [u32; 8] = [94, 308, 529, 387, 793, 878, 204, 26];
}
